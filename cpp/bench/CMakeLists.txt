# pivot_bench_qp: times our DenseQp (warm and cold) on the condensed pivot-MPC QPs of a recorded
# closed-loop run. A program, not a test: it prints a table and writes JSON (see
# docs/benchmarks.md).
add_executable(pivot_bench_qp bench_qp.cpp)
target_link_libraries(pivot_bench_qp PRIVATE pivot::core pivot_warnings pivot_arch)
