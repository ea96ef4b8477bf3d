# libFuzzer targets for every parser of outside data (build with clang, LABBRA_FUZZ=ON).
add_executable(labbra_fuzz_face_data face_data_fuzzer.cpp)
target_link_libraries(labbra_fuzz_face_data PRIVATE labbra::labbra labbra::fitting)
target_compile_options(labbra_fuzz_face_data PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_options(labbra_fuzz_face_data PRIVATE -fsanitize=fuzzer,address,undefined)
# parse_any.h reaches the packed-head decoders, private to the engine.
target_include_directories(labbra_fuzz_face_data PRIVATE ${CMAKE_SOURCE_DIR}/engine/src)
