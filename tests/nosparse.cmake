# Configures, builds and runs the whole test suite without the sparse
# dependencies (FLEXINV_WITH_SPARSE=OFF): the dense and banded library must
# pass its own tests. Run by CTest with -DSRC and -DWORK.
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}")
  endif()
endfunction()
run(${CMAKE_COMMAND} -S ${SRC} -B ${WORK} -DCMAKE_BUILD_TYPE=Release -DFLEXINV_WITH_SPARSE=OFF
    -DFLEXINV_DEV_WERROR=ON -DFLEXINV_TEST_SANITIZERS=OFF)
file(READ ${WORK}/CMakeCache.txt cache)
if(cache MATCHES "FLEXINV_CHOLMOD_LIB:FILEPATH=/")
  message(FATAL_ERROR "the no-sparse build still found CHOLMOD")
endif()
run(${CMAKE_COMMAND} --build ${WORK} -j2)
run(${CMAKE_CTEST_COMMAND} --test-dir ${WORK} --output-on-failure -E install_consumer)
