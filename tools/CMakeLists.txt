# Converters of outside models into the engine's vendored data (docs/default_head.md).
add_executable(labbra_ict_convert ict_convert/ict_convert.cpp)
target_include_directories(labbra_ict_convert PRIVATE ${CMAKE_SOURCE_DIR}/engine/src)
target_link_libraries(labbra_ict_convert PRIVATE labbra::labbra nlohmann_json::nlohmann_json)
target_compile_options(labbra_ict_convert PRIVATE ${LABBRA_WARNINGS} ${LABBRA_SANITIZER_FLAGS})
