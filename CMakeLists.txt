# drivetrain: 13-DOF drivetrain vibration with gear faults, as a C service.
# Targets and their edges (dependencies point inward):
#   dtcore   (core/)   model, solvers, spectra, modal  -> libm, FFTW3, LAPACKE (dlopen)
#   dtapi    (api/)    JSON <-> core structs (cJSON)   -> dtcore
#   dtrender (render/) arrays -> PNG (OSMesa (dlopen), FreeType, libpng)
#   dtproducts (products/) what a finished job yields, the run-folder format -> dtapi
#   dtutil   (util/)   clocks, ids, SHA-256, buffers, counters, the dlopen loader
#   dtplots  (plots/)  the table of plot kinds and their builders -> dtproducts, dtrender
#   dtserve  (server/) the daemon: store (SQLite, PostgreSQL), queue, HTTP -> all above
#                      (server/CMakeLists.txt lists its rooms)
#   drivetrain (cli/)  the commands on files (dtcli: products, plots, api, render, util
#                      only) and `serve` (dtserve)
cmake_minimum_required(VERSION 3.18)
project(drivetrain VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(DT_WERROR "Treat warnings as errors" OFF)
set(DT_SANITIZE "" CACHE STRING "Sanitizers to build with (e.g. address,undefined or thread)")
option(DT_FUZZ "Build libFuzzer targets (needs clang)" OFF)

add_compile_options(-Wall -Wextra -Wshadow -Wconversion)
if(DT_WERROR)
  add_compile_options(-Werror)
endif()
if(DT_SANITIZE)
  add_compile_options(-fsanitize=${DT_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${DT_SANITIZE})
endif()
if(DT_FUZZ)
  # libFuzzer (tests/fuzz): coverage for every target, ASan + UBSan, clang only.
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "DT_FUZZ needs clang (CC=clang)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()
add_compile_definitions(_POSIX_C_SOURCE=200809L)

find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
pkg_check_modules(MHD REQUIRED IMPORTED_TARGET libmicrohttpd)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(PNG REQUIRED IMPORTED_TARGET libpng)
pkg_check_modules(FREETYPE REQUIRED IMPORTED_TARGET freetype2)
pkg_check_modules(LAPACKE REQUIRED IMPORTED_TARGET lapacke)
pkg_check_modules(ZLIB REQUIRED IMPORTED_TARGET zlib)

# dt_soname(VAR DEFAULT LIBS DIRS): VAR := the SONAME of the shared library pkg-config names
# (LIBS in DIRS), read with objdump -p; DEFAULT where it cannot be read; a -DVAR=... given to
# CMake wins. For the libraries the binary does not link but loads on first use by dlopen
# (render/gl_lazy.c, core/lapacke_lazy.c, server/store/pq_lazy.c, server/http/mhd_lazy.c):
# linked, their dependency trees (LLVM; OpenSSL, Kerberos, LDAP; GnuTLS; gfortran) cost every
# drivetrain command their loading and relocation before main. Each soname is also listed in
# BUILD/dlopen-sonames.txt, which the container's runtime stage checks (docker/Dockerfile).
function(dt_soname var default libs dirs)
  if(DEFINED CACHE{${var}})
    set_property(GLOBAL APPEND PROPERTY DT_DLOPEN_SONAMES ${${var}})
    return()
  endif()
  set(soname ${default})
  find_library(${var}_LIB NAMES ${libs} HINTS ${dirs})
  find_program(DT_OBJDUMP objdump)
  if(${var}_LIB AND DT_OBJDUMP)
    execute_process(COMMAND ${DT_OBJDUMP} -p ${${var}_LIB} OUTPUT_VARIABLE dump ERROR_QUIET)
    string(REGEX MATCH "SONAME +([^ \n]+)" m "${dump}")
    if(CMAKE_MATCH_1)
      set(soname ${CMAKE_MATCH_1})
    endif()
  endif()
  set(${var} ${soname} PARENT_SCOPE)
  set_property(GLOBAL APPEND PROPERTY DT_DLOPEN_SONAMES ${soname})
  message(STATUS "${var}: ${soname} (loaded on first use)")
endfunction()

enable_testing()

add_subdirectory(core)
add_subdirectory(api)
add_subdirectory(render)
add_subdirectory(products)
add_subdirectory(util)
add_subdirectory(plots)
add_subdirectory(server)
add_subdirectory(cli)
add_subdirectory(tests)
add_subdirectory(bench)
get_property(DT_DLOPEN_SONAMES GLOBAL PROPERTY DT_DLOPEN_SONAMES)
string(REPLACE ";" "\n" DT_DLOPEN_SONAMES "${DT_DLOPEN_SONAMES}")
file(WRITE ${CMAKE_BINARY_DIR}/dlopen-sonames.txt "${DT_DLOPEN_SONAMES}\n")
