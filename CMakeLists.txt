cmake_minimum_required(VERSION 3.25)
project(labbra VERSION 0.1.0 LANGUAGES CXX)

option(LABBRA_BUILD_TESTS "Build the tests" ON)
option(LABBRA_BUILD_CLI "Build the labbra command-line tool" ON)
option(LABBRA_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(LABBRA_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(LABBRA_BUILD_BENCHMARKS "Build the benchmark program" ON)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

find_package(Vulkan REQUIRED COMPONENTS glslangValidator)
find_package(glm REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
# espeak-ng: the alignment evaluation's third synthetic speaker (engine/src/speech/espeak.cpp).
pkg_check_modules(ESPEAK REQUIRED IMPORTED_TARGET espeak-ng)
find_package(Threads REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED)
# EXT_meshopt_compression (gltfpack's files), decoded on import (engine/src/interop/gltf_meshopt.cpp).
find_package(meshoptimizer CONFIG REQUIRED)

# Warnings are errors on our targets (not globally: we are also a dependency).
set(LABBRA_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wno-missing-field-initializers -Werror)
# Bit-exactness with the GPU path: every multiply and add rounded on its own, never fused,
# never reassociated (docs/bit_exactness.md).
set(LABBRA_EXACT_FLAGS -ffp-contract=off -fno-fast-math)

set(LABBRA_SANITIZER_FLAGS "")
if(LABBRA_SANITIZE)
  # -O1, as the AddressSanitizer documentation advises: the checks are the same, and the
  # end-to-end tests (a head built, speech rendered) run several times faster than at -O0.
  set(LABBRA_SANITIZER_FLAGS -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all -O1)
endif()
if(LABBRA_FUZZ)
  # The library itself carries the coverage instrumentation, so the fuzzer explores the parsers.
  set(LABBRA_SANITIZER_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
endif()

# The npm packages of engine/web/package.json (three.js for the web player, playwright-core and
# the glTF validator for the tests), installed by .ci/setup.
set(LABBRA_NODE_MODULES "${CMAKE_SOURCE_DIR}/build/tools/node_modules" CACHE PATH "node_modules of engine/web/package.json")

include(${CMAKE_SOURCE_DIR}/cmake/EmbedText.cmake)
add_subdirectory(engine)
add_subdirectory(fitting)
if(LABBRA_BUILD_CLI)
  add_subdirectory(cli)
  add_subdirectory(tools)
endif()
if(LABBRA_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(LABBRA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(LABBRA_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
