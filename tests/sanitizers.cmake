# Configures, builds and runs the whole test suite with AddressSanitizer
# and UndefinedBehaviorSanitizer, and checks the flags reach the compile
# line. Run by CTest with -DSRC and -DWORK.
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}")
  endif()
endfunction()
run(${CMAKE_COMMAND} -S ${SRC} -B ${WORK} -DCMAKE_BUILD_TYPE=Debug -DFLEXINV_DEV_ASAN=ON
    -DFLEXINV_DEV_UBSAN=ON -DFLEXINV_DEV_WERROR=ON -DFLEXINV_TEST_SANITIZERS=OFF
    -DCMAKE_EXPORT_COMPILE_COMMANDS=ON)
file(READ ${WORK}/compile_commands.json cc)
if(NOT cc MATCHES "-fsanitize=address" OR NOT cc MATCHES "-fsanitize=undefined")
  message(FATAL_ERROR "sanitizer flags do not reach the compile line")
endif()
run(${CMAKE_COMMAND} --build ${WORK} -j2)
set(ENV{ASAN_OPTIONS} "detect_leaks=1:abort_on_error=0")
set(ENV{UBSAN_OPTIONS} "print_stacktrace=1:halt_on_error=1")
run(${CMAKE_CTEST_COMMAND} --test-dir ${WORK} --output-on-failure -E install_consumer)
