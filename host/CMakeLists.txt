cmake_minimum_required(VERSION 3.25)
project(brace_host LANGUAGES C CXX)

# brace host: the `brace` CLI and `braced` daemon, plus the modules they are made of
# (one folder per module under src/, headers in include/brace/). Built by the top-level Makefile.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_C_STANDARD 11)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(PROTOCOL_GEN "${CMAKE_SOURCE_DIR}/../protocol/build" CACHE PATH "lcm-gen output (C, C++, Python)")
set(LCM_INCLUDE "" CACHE PATH "LCM headers (from the lcm wheel in .venv)")
set(BRACE_SANITIZE "" CACHE STRING "e.g. address,undefined")
set(FIRMWARE_CORE "${CMAKE_SOURCE_DIR}/../firmware/core")
# The constants' names (protocol/gen_names.py) come with the rest of the generated code.
if(NOT EXISTS "${PROTOCOL_GEN}/c/brace_names.h")
  message(FATAL_ERROR "${PROTOCOL_GEN}/c/brace_names.h is missing (generated protocol code older than "
                      "protocol/gen_names.py); run make protocol")
endif()

# The hot modules (vision, grasp search, planner, learning) are optimised whatever the build type.
# Under the sanitizers -O1 (what ASan's documentation advises): -O3 with ASan+UBSan took 110 s to
# compile suggest.cpp alone, -O1 62 s, and the sanitized build is only for the tests.
set(BRACE_HOT_OPT -O3)
if(BRACE_SANITIZE)
  add_compile_options(-fsanitize=${BRACE_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${BRACE_SANITIZE})
  set(BRACE_HOT_OPT -O1)
  # Line tables are all a sanitizer report needs; full debug info of the Eigen-heavy modules made
  # each compile about a third slower (scene_io.cpp: 52 s CPU with -g, 33 s with -g1).
  add_compile_options(-g1)
endif()
add_compile_options(-Wall -Wextra)

# libFuzzer targets of the file parsers (host/fuzz/; clang, its own build dir host/build-fuzz): only
# those are configured, none of the modules, the CLI or the tests.
option(BRACE_FUZZ "build the host fuzz targets instead of brace (needs clang)" OFF)
if(BRACE_FUZZ)
  add_subdirectory(fuzz)
  return()
endif()

find_package(lcm REQUIRED)
find_package(GTest REQUIRED)
enable_testing()

# The link types' generated C code and the one C link codec shared with the firmware.
set(LINK_TYPES hello_t joint_config_t segment_t command_t link_ack_t controller_status_t controller_fault_t)
set(LINK_GEN_SRC "")
foreach(t ${LINK_TYPES})
  list(APPEND LINK_GEN_SRC "${PROTOCOL_GEN}/c/brace_${t}.c")
endforeach()
file(GLOB LINK_CODEC_SRC "${FIRMWARE_CORE}/link_*.c" "${FIRMWARE_CORE}/crc16.c" "${FIRMWARE_CORE}/cobs.c")
add_library(brace_linkcodec STATIC ${LINK_GEN_SRC} ${LINK_CODEC_SRC})
target_include_directories(brace_linkcodec PUBLIC "${PROTOCOL_GEN}/c" "${FIRMWARE_CORE}" "${CMAKE_SOURCE_DIR}/../firmware/hal" ${LCM_INCLUDE})
set_source_files_properties(${LINK_GEN_SRC} PROPERTIES COMPILE_OPTIONS "-w")

# Each module adds its own library brace_<module> from src/<module>/ (and appends it to
# BRACE_MODULE_LIBS with PARENT_SCOPE); the CLI and the tests link them all.
set(BRACE_MODULE_LIBS "")
foreach(module link vision calib assembly grasp learn arm daemon)
  if(EXISTS "${CMAKE_SOURCE_DIR}/src/${module}/CMakeLists.txt")
    add_subdirectory(src/${module})
  endif()
endforeach()
add_subdirectory(src/cli)
add_subdirectory(tests)
