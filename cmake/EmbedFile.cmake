# cmake -DINPUT=file -DOUTPUT=file.inc -DNAME=symbol -P EmbedFile.cmake
# Writes a C++ fragment defining `std::string_view NAME()` returning the file's bytes.
file(READ "${INPUT}" hex HEX)
string(LENGTH "${hex}" len)
math(EXPR bytes "${len} / 2")
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," body "${hex}")
file(WRITE "${OUTPUT}.tmp"
  "// Generated from ${INPUT} by cmake/EmbedFile.cmake. Do not edit.\n"
  "static const unsigned char ${NAME}_bytes[] = {${body}0x00};\n"
  "inline std::string_view ${NAME}() { return {reinterpret_cast<const char*>(${NAME}_bytes), ${bytes}}; }\n")
file(RENAME "${OUTPUT}.tmp" "${OUTPUT}")
