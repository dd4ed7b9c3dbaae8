# The distributed backend's scaling benchmark (bench/mpi_scaling.c), built
# with FLEXINV_WITH_SLEPC; bench/mpi_scaling.sh runs it.
add_executable(mpi_scaling ${PROJECT_SOURCE_DIR}/bench/mpi_scaling.c)
set_target_properties(mpi_scaling PROPERTIES C_STANDARD 11 C_EXTENSIONS OFF
  RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
target_compile_definitions(mpi_scaling PRIVATE _POSIX_C_SOURCE=200809L)
target_include_directories(mpi_scaling PRIVATE ${PROJECT_SOURCE_DIR}/bench)
target_link_libraries(mpi_scaling PRIVATE flexinv::flexinv_mpi m)
flexinv_target_flags(mpi_scaling)
