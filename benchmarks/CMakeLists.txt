# The benchmark program: `build/benchmarks/labbra_bench [--quick] --out benchmarks/results/FILE.md`.
add_executable(labbra_bench labbra_bench.cpp)
target_link_libraries(labbra_bench PRIVATE labbra::labbra Threads::Threads)
target_compile_options(labbra_bench PRIVATE ${LABBRA_WARNINGS} -O3)
add_executable(labbra_fit_bench fit_bench.cpp)
target_link_libraries(labbra_fit_bench PRIVATE labbra::fitting)
target_compile_options(labbra_fit_bench PRIVATE ${LABBRA_WARNINGS} -O3)
