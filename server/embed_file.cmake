# Generates a C file holding one file's bytes as a NUL-terminated array:
#   const char NAME[]; const unsigned long NAME_len;
# Run as: cmake -DIN=<file> -DOUT=<file.c> -DNAME=<symbol> -P embed_file.cmake
file(READ ${IN} hex HEX)
string(LENGTH "${hex}" n2)
math(EXPR n "${n2} / 2")
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," hex "${hex}")
file(WRITE ${OUT}.tmp "/* Generated from ${IN} by server/embed_file.cmake. Do not edit. */\n"
  "const char ${NAME}[] = {${hex}0x00};\nconst unsigned long ${NAME}_len = ${n};\n")
execute_process(COMMAND ${CMAKE_COMMAND} -E copy_if_different ${OUT}.tmp ${OUT})
