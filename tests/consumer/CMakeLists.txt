# A program that uses labbra the way a game does: through the installed CMake package, on its own
# Vulkan device. Built in CI against `cmake --install` of the engine (.ci/test).
cmake_minimum_required(VERSION 3.25)
project(labbra_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(labbra 0.1 REQUIRED)
add_executable(labbra_consumer main.cpp)
target_link_libraries(labbra_consumer PRIVATE labbra::labbra)
