# The lip-model fitter: the only part of labbra that links Ceres (the engine loads its output).
find_package(Ceres REQUIRED)
add_library(labbra_fitting
  src/vcv_format.cpp
  src/synthetic.cpp
  src/rbf_fit.cpp
  src/outputs.cpp)
add_library(labbra::fitting ALIAS labbra_fitting)
target_include_directories(labbra_fitting PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(labbra_fitting PUBLIC labbra::labbra PRIVATE Ceres::ceres nlohmann_json::nlohmann_json)
target_compile_options(labbra_fitting PRIVATE ${LABBRA_WARNINGS} ${LABBRA_SANITIZER_FLAGS})
