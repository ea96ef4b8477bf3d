# The command-line tool: argument parsing (CLI11, header-only) over one library call per subcommand.
find_package(CLI11 CONFIG REQUIRED)
add_executable(labbra_cli main.cpp)
set_target_properties(labbra_cli PROPERTIES OUTPUT_NAME labbra RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
target_link_libraries(labbra_cli PRIVATE labbra::labbra labbra::fitting CLI11::CLI11)
target_compile_options(labbra_cli PRIVATE ${LABBRA_WARNINGS} ${LABBRA_SANITIZER_FLAGS})
