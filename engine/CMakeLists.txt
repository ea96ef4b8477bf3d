# ---- shaders: compiled with glslang at build time, embedded as uint32_t arrays ----
set(LABBRA_SHADERS face.vert face.frag shadow.vert deform.comp face_normals.comp normals.comp morph.comp)
set(LABBRA_SHADER_HEADERS "")
file(GLOB LABBRA_SHADER_INCLUDES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/engine/include/labbra/face/gpu_shared.h
  ${CMAKE_SOURCE_DIR}/shaders/*.glsl)
foreach(shader ${LABBRA_SHADERS})
  string(REPLACE "." "_" symbol "${shader}")
  set(header ${CMAKE_BINARY_DIR}/generated/${symbol}_spv.h)
  add_custom_command(
    OUTPUT ${header}
    COMMAND Vulkan::glslangValidator -V --target-env vulkan1.2 -I${CMAKE_SOURCE_DIR}/engine/include
            --vn ${symbol}_spv -o ${header} ${CMAKE_SOURCE_DIR}/shaders/${shader}
    DEPENDS ${CMAKE_SOURCE_DIR}/shaders/${shader} ${LABBRA_SHADER_INCLUDES}
    COMMENT "glslang: ${shader}")
  list(APPEND LABBRA_SHADER_HEADERS ${header})
endforeach()

# ---- per-face data embedded at build time ----
set(LABBRA_EMBEDDED "")
foreach(pair "default_head_zones_json=engine/data/default_head/zones.json"
             "default_head_regions_json=engine/data/default_head/regions.json"
             "default_head_high_level_json=engine/data/default_head/high_level.json"
             "default_scene_json=scenes/default.json"
             "italian_targets_csv=engine/data/italian/targets.csv"
             "italian_lip_model_json=engine/data/italian/lip_model.json"
             "web_index_html=engine/web/index.html"
             "web_player_js=engine/web/player.js"
             "web_human_test_html=engine/web/human_test.html")
  string(REPLACE "=" ";" parts "${pair}")
  list(GET parts 0 symbol)
  list(GET parts 1 input)
  set(out ${CMAKE_BINARY_DIR}/generated/${symbol}.inc)
  labbra_embed_text(INPUT ${CMAKE_SOURCE_DIR}/${input} OUTPUT ${out} NAME ${symbol})
  list(APPEND LABBRA_EMBEDDED ${out})
endforeach()
set(embedded_header ${CMAKE_BINARY_DIR}/generated/embedded_data.h)
file(WRITE ${embedded_header}.in
  "#pragma once\n#include <string_view>\nnamespace labbra::embedded {\n"
  "#include \"default_head_zones_json.inc\"\n#include \"default_head_regions_json.inc\"\n"
  "#include \"default_scene_json.inc\"\n#include \"italian_targets_csv.inc\"\n"
  "#include \"italian_lip_model_json.inc\"\n#include \"default_head_high_level_json.inc\"\n"
  "#include \"web_index_html.inc\"\n#include \"web_player_js.inc\"\n#include \"web_human_test_html.inc\"\n}\n")
configure_file(${embedded_header}.in ${embedded_header} COPYONLY)

# The vendored scanned head (docs/default_head.md) and the rig template's positions: binary files
# assembled in with .incbin.
file(GLOB_RECURSE LABBRA_BINARY_DATA CONFIGURE_DEPENDS RELATIVE ${CMAKE_SOURCE_DIR}/engine/data
  ${CMAKE_SOURCE_DIR}/engine/data/ict_head/* ${CMAKE_SOURCE_DIR}/engine/data/default_head/*.bin)
list(SORT LABBRA_BINARY_DATA)
list(TRANSFORM LABBRA_BINARY_DATA PREPEND ${CMAKE_SOURCE_DIR}/engine/data/ OUTPUT_VARIABLE LABBRA_BINARY_DATA_PATHS)
set(embedded_binaries ${CMAKE_BINARY_DIR}/generated/embedded_files.cpp)
include(${CMAKE_SOURCE_DIR}/cmake/EmbedBinaries.cmake)
labbra_embed_binaries(ROOT ${CMAKE_SOURCE_DIR}/engine/data FILES ${LABBRA_BINARY_DATA} OUTPUT ${embedded_binaries})
# .incbin reads the files when the generated source is compiled: rebuild it when they change.
set_source_files_properties(${embedded_binaries} PROPERTIES OBJECT_DEPENDS "${LABBRA_BINARY_DATA_PATHS}")

add_library(labbra
  src/util/files.cpp
  src/util/image.cpp
  src/util/sha256.cpp
  src/util/subprocess.cpp
  src/util/version.cpp
  src/mpeg4/animation.cpp
  src/mpeg4/fap_stream.cpp
  src/mpeg4/high_level.cpp
  src/mpeg4/mpeg4.cpp
  src/face/default_head.cpp
  src/face/deform.cpp
  src/face/face.cpp
  src/face/fap_listing.cpp
  src/face/head_generator.cpp
  src/face/packed_mesh.cpp
  src/face/auto_rig.cpp
  src/face/scanned_head.cpp
  src/gpu/camera.cpp
  src/gpu/check.cpp
  src/gpu/deform_pass.cpp
  src/gpu/face_renderer.cpp
  src/gpu/morph_baseline.cpp
  src/gpu/raster_pass.cpp
  src/gpu/renderer.cpp
  src/gpu/resources.cpp
  src/gpu/timing.cpp
  src/gpu/vulkan_context.cpp
  src/media/captions.cpp
  src/media/image_draw.cpp
  src/media/scene.cpp
  src/media/video.cpp
  src/speech/aligner.cpp
  src/speech/alignment.cpp
  src/speech/audio_features.cpp
  src/speech/audio.cpp
  src/speech/articulation.cpp
  src/speech/coarticulation.cpp
  src/speech/espeak.cpp
  src/speech/festival.cpp
  src/speech/italian_text.cpp
  src/speech/lip_model.cpp
  src/speech/noise.cpp
  src/bridge/articulation_faps.cpp
  src/bridge/blendshape_drive.cpp
  src/bridge/high_level_faps.cpp
  src/bridge/speech_faps.cpp
  src/interop/face_source.cpp
  src/interop/asset_animation.cpp
  src/interop/gltf_export.cpp
  src/interop/gltf_meshopt.cpp
  src/interop/gltf_import.cpp
  src/interop/rig_report.cpp
  src/interop/rig_sheet.cpp
  src/interop/web_export.cpp
  src/apps/align.cpp
  src/apps/batch.cpp
  src/apps/export.cpp
  src/apps/human_test.cpp
  src/apps/lipreading.cpp
  src/apps/lipreading_analysis.cpp
  src/apps/lipreading_reader.cpp
  src/apps/manifest.cpp
  src/apps/pose.cpp
  src/apps/render.cpp
  src/apps/speak.cpp
  ${LABBRA_SHADER_HEADERS}
  ${LABBRA_EMBEDDED}
  ${embedded_binaries})
add_library(labbra::labbra ALIAS labbra)
target_include_directories(labbra
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
  PRIVATE ${CMAKE_BINARY_DIR}/generated src)
# The header-only libraries (GLM, JSON) stay out of the installed interface: no public header
# includes them (labbra/util/vec.h is the API's vector type). The static
# library's link dependencies (Vulkan, Debian's libstb, libtinygltf, libmeshoptimizer and libespeak-ng, threads)
# are found again by labbraConfig.cmake.
target_link_libraries(labbra
  PRIVATE $<BUILD_INTERFACE:glm::glm> Vulkan::Vulkan PkgConfig::STB PkgConfig::ESPEAK Threads::Threads TinyGLTF::TinyGLTF meshoptimizer::meshoptimizer $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
target_compile_options(labbra PRIVATE ${LABBRA_WARNINGS} ${LABBRA_EXACT_FLAGS} ${LABBRA_SANITIZER_FLAGS})
target_compile_definitions(labbra PRIVATE LABBRA_VERSION="${PROJECT_VERSION}" LABBRA_THREE_DIR="${LABBRA_NODE_MODULES}/three")
target_link_options(labbra PUBLIC ${LABBRA_SANITIZER_FLAGS})
set_target_properties(labbra PROPERTIES POSITION_INDEPENDENT_CODE ON)

# ---- the installable CMake package: find_package(labbra) -> labbra::labbra ----
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS labbra EXPORT labbraTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/labbra DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT labbraTargets NAMESPACE labbra:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/labbra)
configure_package_config_file(${CMAKE_SOURCE_DIR}/cmake/labbraConfig.cmake.in
  ${CMAKE_BINARY_DIR}/labbraConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/labbra)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/labbraConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/labbraConfig.cmake ${CMAKE_BINARY_DIR}/labbraConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/labbra)
