# Google Benchmark micro-benchmarks of the per-sample kernels, on the same synthetic volumes the
# tests use (render/phantoms/synthetic.h). Whole-renderer scenarios are `vobj bench overlap|layout|accuracy`.
find_package(benchmark REQUIRED)
add_executable(vobj-microbench microbench.cpp)
target_link_libraries(vobj-microbench PRIVATE vobj::render benchmark::benchmark vobj::warnings)
set_target_properties(vobj-microbench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
