# labbra_embed_text(INPUT file OUTPUT file.inc NAME symbol): a build step that writes a C++
# fragment defining `std::string_view NAME()` with the file's bytes (cmake/EmbedFile.cmake), run
# again when the file changes. The engine's data, the fitting's lip region and the benchmark's
# frames are embedded with it.
function(labbra_embed_text)
  cmake_parse_arguments(EMBED "" "INPUT;OUTPUT;NAME" "" ${ARGN})
  file(RELATIVE_PATH shown ${CMAKE_SOURCE_DIR} ${EMBED_INPUT})
  add_custom_command(
    OUTPUT ${EMBED_OUTPUT}
    COMMAND ${CMAKE_COMMAND} -DINPUT=${EMBED_INPUT} -DOUTPUT=${EMBED_OUTPUT} -DNAME=${EMBED_NAME}
            -P ${CMAKE_SOURCE_DIR}/cmake/EmbedFile.cmake
    DEPENDS ${EMBED_INPUT} ${CMAKE_SOURCE_DIR}/cmake/EmbedFile.cmake
    COMMENT "embed: ${shown}")
endfunction()
