# Builds the library and test_threads with clang -fsanitize=thread in a
# sub-build and runs test_threads under ThreadSanitizer (halt_on_error=1:
# any report fails). OpenBLAS and libgomp are not instrumented; tsan.supp
# suppresses the reports inside them only (see there). A negative control
# (test_threads --shared-context: two threads on one context, which the
# thread contract forbids) must be reported, in flexinv code.
# Run by CTest with -DSRC, -DWORK and -DSUPP.
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}")
  endif()
endfunction()

find_program(FLEXINV_CLANG NAMES clang clang-14 REQUIRED)
# The TSan runtime ships separately on Debian (libclang-rt-14-dev).
execute_process(COMMAND ${FLEXINV_CLANG} -print-file-name=libclang_rt.tsan-x86_64.a
                OUTPUT_VARIABLE rt OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT IS_ABSOLUTE "${rt}" OR NOT EXISTS "${rt}")
  message(FATAL_ERROR "no ThreadSanitizer runtime for ${FLEXINV_CLANG} "
                      "(Debian: libclang-rt-14-dev)")
endif()

# CMAKE_C_FLAGS reaches every compile and link line of the sub-build (the
# top level has per-target options for ASan/UBSan only). Debug keeps -O1
# (Release would append -O3).
run(${CMAKE_COMMAND} -S ${SRC} -B ${WORK} -DCMAKE_C_COMPILER=${FLEXINV_CLANG}
    -DCMAKE_BUILD_TYPE=Debug "-DCMAKE_C_FLAGS=-fsanitize=thread -g -O1"
    -DFLEXINV_BUILD_EXAMPLES=OFF -DFLEXINV_TEST_SANITIZERS=OFF
    -DCMAKE_EXPORT_COMPILE_COMMANDS=ON)
file(READ ${WORK}/compile_commands.json cc)
if(NOT cc MATCHES "-fsanitize=thread[^\n]*src/api\\.c")
  message(FATAL_ERROR "-fsanitize=thread does not reach the library's compile line")
endif()
run(${CMAKE_COMMAND} --build ${WORK} --target test_threads -j2)
set(exe ${WORK}/tests/test_threads)

set(ENV{TSAN_OPTIONS}
    "halt_on_error=1:second_deadlock_stack=1:print_suppressions=1:suppressions=${SUPP}")

# 1. The concurrency test: no report outside OpenBLAS/libgomp, all checks pass.
execute_process(COMMAND ${exe} 1 RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message("${out}${err}")
if(NOT rc EQUAL 0 OR err MATCHES "WARNING: ThreadSanitizer")
  message(FATAL_ERROR "test_threads under ThreadSanitizer failed (${rc})")
endif()

# 2. Negative control: a real race in flexinv code is reported despite tsan.supp.
execute_process(COMMAND ${exe} --shared-context RESULT_VARIABLE rc
                OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc EQUAL 0 OR NOT err MATCHES "WARNING: ThreadSanitizer: data race"
   OR NOT err MATCHES "flexinv_compute")
  message("${out}${err}")
  message(FATAL_ERROR "ThreadSanitizer did not report two threads on one context (${rc})")
endif()
message("negative control: two threads on one context reported as a data race in flexinv "
        "code, as it must be")
