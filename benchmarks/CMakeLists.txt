# The benchmark programs, each writing its results as Markdown: e.g.
# `build/benchmarks/labbra_bench [--quick] --out benchmarks/results/FILE.md`.
function(labbra_benchmark name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_compile_options(${name} PRIVATE ${LABBRA_WARNINGS} -O3)
endfunction()

labbra_benchmark(labbra_bench labbra_bench.cpp labbra::labbra Threads::Threads)
# The dense morph-target baseline is internal to the library (engine/src/gpu/morph_baseline.h).
target_include_directories(labbra_bench PRIVATE ${CMAKE_SOURCE_DIR}/engine/src)
labbra_benchmark(labbra_fit_bench fit_bench.cpp labbra::fitting)
labbra_benchmark(labbra_speech_bench speech_bench.cpp labbra::labbra)
labbra_benchmark(labbra_lipreading_bench lipreading_bench.cpp labbra::labbra)
labbra_benchmark(labbra_batch_bench batch_bench.cpp labbra::labbra)
