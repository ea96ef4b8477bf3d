# Programs that use labbra the way its users do, through the installed CMake package: a game on
# its own Vulkan device (labbra::labbra), and a speech scientist fitting the lip model
# (labbra::fitting, the optional component). Built in CI against `cmake --install` (.ci/test).
cmake_minimum_required(VERSION 3.25)
project(labbra_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(labbra 0.1 REQUIRED COMPONENTS fitting)
add_executable(labbra_consumer main.cpp)
target_link_libraries(labbra_consumer PRIVATE labbra::labbra)
add_executable(labbra_fit_consumer fit_main.cpp)
target_link_libraries(labbra_fit_consumer PRIVATE labbra::fitting)
