# Generates a C file holding one file's bytes as a NUL-terminated array:
#   const char NAME[]; const unsigned long NAME_len;
# Run as: cmake -DIN=<file> -DOUT=<file.c> -DNAME=<symbol> -P embed_file.cmake
# Each byte is cast to char, so files may hold UTF-8 (bytes above 0x7f) under -Wconversion.
file(READ ${IN} hex HEX)
string(LENGTH "${hex}" n2)
math(EXPR n "${n2} / 2")
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "(char)0x\\1," hex "${hex}")
file(WRITE ${OUT}.tmp "/* Generated from ${IN} by server/http/embed_file.cmake. Do not edit. */\n"
  "const char ${NAME}[] = {${hex}0x00};\nconst unsigned long ${NAME}_len = ${n};\n")
execute_process(COMMAND ${CMAKE_COMMAND} -E copy_if_different ${OUT}.tmp ${OUT})
