# Builds the libFuzzer target of the API with clang (ASan + UBSan), replays
# the committed corpus (regression inputs) and fuzzes for a bounded time.
# Run by CTest with -DSRC, -DWORK, -DCLANG, -DDEFS, -DINCS, -DLIBS, -DSECONDS.
# A long run: tests/fuzz.cmake with -DSECONDS=3600, or the binary itself:
#   $WORK/fuzz_api -max_total_time=3600 $WORK/corpus
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK}/corpus)
file(GLOB sources ${SRC}/src/*.c)
set(inc_flags "")
foreach(d ${INCS})
  list(APPEND inc_flags -I${d})
endforeach()
execute_process(COMMAND ${CLANG} -g -O1 -std=c11 -ffp-contract=off
                        -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
                        -I${SRC}/include ${inc_flags} ${DEFS}
                        ${SRC}/tests/fuzz/fuzz_api.c ${sources} ${LIBS} -lm
                        -o ${WORK}/fuzz_api
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "building the fuzz target with ${CLANG} failed (${rc})")
endif()
file(GLOB seeds ${SRC}/tests/fuzz/corpus_api/*)
file(COPY ${seeds} DESTINATION ${WORK}/corpus)
execute_process(COMMAND ${WORK}/fuzz_api -max_total_time=${SECONDS} -rss_limit_mb=4096
                        -print_final_stats=1 ${WORK}/corpus
                WORKING_DIRECTORY ${WORK} RESULT_VARIABLE rc
                OUTPUT_VARIABLE out ERROR_VARIABLE err)
string(REGEX MATCH "stat::number_of_executed_units: *[0-9]+" runs "${err}")
message(STATUS "fuzz_api: ${runs}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "fuzz_api found a failure (exit ${rc}); the input is in ${WORK}:\n${err}")
endif()
