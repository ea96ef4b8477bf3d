# The benchmark programs, each writing its results as Markdown: e.g.
# `build/benchmarks/labbra_bench [--quick] --out benchmarks/results/FILE.md [--json FILE.json]`;
# benchmarks/README.md says what each measures, and how to run labbra_bench on a GPU machine
# (benchmarks/gpu.sh).
function(labbra_benchmark name)
  add_executable(${name} ${ARGN})
  target_compile_options(${name} PRIVATE ${LABBRA_WARNINGS} -O3)
endfunction()

# The device's STREAM triad (benchmarks/triad.comp), embedded like the engine's shaders.
set(triad_header ${CMAKE_CURRENT_BINARY_DIR}/triad_comp_spv.h)
add_custom_command(
  OUTPUT ${triad_header}
  COMMAND Vulkan::glslangValidator -V --target-env vulkan1.2 --vn triad_comp_spv -o ${triad_header}
          ${CMAKE_CURRENT_SOURCE_DIR}/triad.comp
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/triad.comp
  COMMENT "glslang: benchmarks/triad.comp")

# The frames it deforms: the README demo sentence's FAP stream (`labbra say ... --fap`, with its
# head motion, blinks and gaze), embedded so that the binary runs where Festival is not.
set(readme_demo_fap ${CMAKE_CURRENT_BINARY_DIR}/readme_demo_fap.inc)
labbra_embed_text(INPUT ${CMAKE_CURRENT_SOURCE_DIR}/data/readme_demo.fap OUTPUT ${readme_demo_fap} NAME readme_demo_fap)
labbra_benchmark(labbra_bench labbra_bench.cpp gpu_triad.cpp ${triad_header} ${readme_demo_fap})
target_link_libraries(labbra_bench PRIVATE labbra::labbra Threads::Threads Vulkan::Vulkan nlohmann_json::nlohmann_json)
# The dense CPU baseline rounds every multiply and add as the reference does (no fused
# multiply-add), so that it gives the reference's bits.
target_compile_options(labbra_bench PRIVATE ${LABBRA_EXACT_FLAGS})
# The dense morph-target baseline and the GPU timestamps are internal to the library
# (engine/src/gpu/morph_baseline.h, engine/src/gpu/timing.h).
target_include_directories(labbra_bench PRIVATE ${CMAKE_SOURCE_DIR}/engine/src ${CMAKE_CURRENT_BINARY_DIR})
labbra_benchmark(labbra_fit_bench fit_bench.cpp)
target_link_libraries(labbra_fit_bench PRIVATE labbra::fitting)
labbra_benchmark(labbra_speech_bench speech_bench.cpp)
target_link_libraries(labbra_speech_bench PRIVATE labbra::labbra)
labbra_benchmark(labbra_lipreading_bench lipreading_bench.cpp)
target_link_libraries(labbra_lipreading_bench PRIVATE labbra::labbra)
labbra_benchmark(labbra_batch_bench batch_bench.cpp)
target_link_libraries(labbra_batch_bench PRIVATE labbra::labbra)
labbra_benchmark(labbra_alignment_bench alignment_bench.cpp)
target_link_libraries(labbra_alignment_bench PRIVATE labbra::labbra)
