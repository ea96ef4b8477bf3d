# The lip-model fitter: the only part of labbra that links Ceres (the engine loads its output).
# Installed as the optional component `fitting` of the CMake package:
#   find_package(labbra COMPONENTS fitting)  ->  labbra::fitting
find_package(Ceres REQUIRED)
add_library(labbra_fitting
  src/vcv_format.cpp
  src/synthetic.cpp
  src/rbf_fit.cpp
  src/outputs.cpp
  src/corpus_fit.cpp
  src/expressions.cpp
  ${CMAKE_BINARY_DIR}/generated/fitting/ict_lip_region_json.inc)
add_library(labbra::fitting ALIAS labbra_fitting)
# The expression match's committed lip region (fitting/data), embedded at build time.
set(lip_region_inc ${CMAKE_BINARY_DIR}/generated/fitting/ict_lip_region_json.inc)
labbra_embed_text(INPUT ${CMAKE_CURRENT_SOURCE_DIR}/data/ict_lip_region.json OUTPUT ${lip_region_inc}
                  NAME ict_lip_region_json)
file(WRITE ${CMAKE_BINARY_DIR}/generated/fitting/fitting_embedded.h.in
  "#pragma once\n#include <string_view>\nnamespace labbra::embedded {\n#include \"ict_lip_region_json.inc\"\n}\n")
configure_file(${CMAKE_BINARY_DIR}/generated/fitting/fitting_embedded.h.in
  ${CMAKE_BINARY_DIR}/generated/fitting/fitting_embedded.h COPYONLY)
target_include_directories(labbra_fitting
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
  PRIVATE ${CMAKE_SOURCE_DIR}/engine/src  # the engine's private helpers (util/text_tokens.h, media/image_draw.h)
          ${CMAKE_BINARY_DIR}/generated/fitting)
# Ceres stays out of the public header; the static library's consumers link it (labbraConfig.cmake
# finds it when the component is asked for). The JSON library is header-only and private.
target_link_libraries(labbra_fitting PUBLIC labbra::labbra
  PRIVATE Ceres::ceres $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
target_compile_options(labbra_fitting PRIVATE ${LABBRA_WARNINGS} ${LABBRA_SANITIZER_FLAGS})
set_target_properties(labbra_fitting PROPERTIES EXPORT_NAME fitting POSITION_INDEPENDENT_CODE ON)

include(GNUInstallDirs)
install(TARGETS labbra_fitting EXPORT labbraFittingTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(FILES include/labbra/fitting/fitting.h include/labbra/fitting/expressions.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/labbra/fitting)
install(EXPORT labbraFittingTargets NAMESPACE labbra:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/labbra)
