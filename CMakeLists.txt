cmake_minimum_required(VERSION 3.18)
project(reflecta VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Only RF_EXTERN declarations (include/reflecta/common.h) leave the shared library.
set(CMAKE_C_VISIBILITY_PRESET hidden)
set(CMAKE_VISIBILITY_INLINES_HIDDEN ON)

option(RF_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(RF_WERROR "Treat warnings as errors" ON)
option(RF_FUZZ "Build libFuzzer targets (clang only)" OFF)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

set(RF_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wstrict-prototypes
    -Wno-sign-conversion)
if(RF_WERROR)
  list(APPEND RF_WARNINGS -Werror)
endif()
add_compile_definitions(_POSIX_C_SOURCE=200809L)

if(RF_FUZZ AND CMAKE_C_COMPILER_ID MATCHES "Clang")
  # Instrument the library too, or libFuzzer sees only the target's edges.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

if(RF_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(PkgConfig REQUIRED)
pkg_check_modules(PROTOBUF_C REQUIRED IMPORTED_TARGET libprotobuf-c)
find_program(PROTOC_C NAMES protoc-c REQUIRED)
find_package(Threads REQUIRED)
find_library(MATH_LIB m)

# ---- protobuf schemas -> generated C ----
file(GLOB RF_PROTOS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/proto/*.proto)
set(RF_PROTO_OUT ${CMAKE_BINARY_DIR}/proto)
file(MAKE_DIRECTORY ${RF_PROTO_OUT})
set(RF_PROTO_SRCS)
foreach(p ${RF_PROTOS})
  get_filename_component(stem ${p} NAME_WE)
  set(c ${RF_PROTO_OUT}/${stem}.pb-c.c)
  set(h ${RF_PROTO_OUT}/${stem}.pb-c.h)
  add_custom_command(OUTPUT ${c} ${h}
    COMMAND ${PROTOC_C} --proto_path=${CMAKE_SOURCE_DIR}/proto --c_out=${RF_PROTO_OUT} ${p}
    DEPENDS ${p} COMMENT "protoc-c ${stem}.proto")
  list(APPEND RF_PROTO_SRCS ${c})
endforeach()
add_library(rf_proto OBJECT ${RF_PROTO_SRCS})
target_include_directories(rf_proto PUBLIC ${RF_PROTO_OUT})
target_link_libraries(rf_proto PUBLIC PkgConfig::PROTOBUF_C)
set_target_properties(rf_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

# ---- optional libraries used by later stages ----
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
pkg_check_modules(EXPAT REQUIRED IMPORTED_TARGET expat)

# ---- the version header, from project(VERSION) ----
set(RF_GEN_INC ${CMAKE_BINARY_DIR}/include)
configure_file(${CMAKE_SOURCE_DIR}/include/reflecta/version.h.in
               ${RF_GEN_INC}/reflecta/version.h @ONLY)

# ---- the library ----
# One folder a stage (docs/design.md): core, io, filter, map, export, live, voice.
set(RF_STAGES core io filter map export live voice)
set(RF_LIB_SRCS)
set(RF_STAGE_DIRS)
foreach(stage ${RF_STAGES})
  file(GLOB stage_srcs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/${stage}/*.c)
  list(APPEND RF_LIB_SRCS ${stage_srcs})
  list(APPEND RF_STAGE_DIRS ${CMAKE_SOURCE_DIR}/src/${stage})
endforeach()
add_library(reflecta STATIC ${RF_LIB_SRCS} $<TARGET_OBJECTS:rf_proto>)
target_include_directories(reflecta PUBLIC ${CMAKE_SOURCE_DIR}/include ${RF_GEN_INC}
                           PRIVATE ${RF_STAGE_DIRS} ${RF_PROTO_OUT})
target_compile_options(reflecta PRIVATE ${RF_WARNINGS})
target_link_libraries(reflecta PUBLIC PkgConfig::PROTOBUF_C Threads::Threads ${MATH_LIB})
if(CJSON_FOUND)
  target_link_libraries(reflecta PUBLIC PkgConfig::CJSON)
endif()
if(EXPAT_FOUND)
  target_link_libraries(reflecta PUBLIC PkgConfig::EXPAT)
  target_compile_definitions(reflecta PRIVATE RF_HAVE_EXPAT=1)
endif()
# liblo: OSC for the live sources (kinect-osc, vmc) and VMC output.
pkg_check_modules(LIBLO REQUIRED IMPORTED_TARGET liblo)
target_link_libraries(reflecta PUBLIC PkgConfig::LIBLO)
# PocketSphinx and espeak-ng: spoken commands, spoken feedback and visemes.
pkg_check_modules(POCKETSPHINX REQUIRED IMPORTED_TARGET pocketsphinx)
pkg_check_modules(ESPEAK_NG REQUIRED IMPORTED_TARGET espeak-ng)
pkg_get_variable(POCKETSPHINX_MODELDIR pocketsphinx modeldir)
# Debian's pocketsphinx.pc names /usr/include/sphinxbase, which does not exist (the
# headers live in the multiarch directory it also names); CMake refuses such a target.
get_target_property(RF_PS_INC PkgConfig::POCKETSPHINX INTERFACE_INCLUDE_DIRECTORIES)
set(RF_PS_INC_OK)
foreach(d ${RF_PS_INC})
  if(EXISTS ${d})
    list(APPEND RF_PS_INC_OK ${d})
  endif()
endforeach()
set_target_properties(PkgConfig::POCKETSPHINX PROPERTIES INTERFACE_INCLUDE_DIRECTORIES
                      "${RF_PS_INC_OK}")
target_link_libraries(reflecta PUBLIC PkgConfig::POCKETSPHINX PkgConfig::ESPEAK_NG)
if(POCKETSPHINX_MODELDIR)
  target_compile_definitions(reflecta PRIVATE RF_POCKETSPHINX_MODELDIR="${POCKETSPHINX_MODELDIR}")
endif()
# ALSA (optional): microphone capture and audio output for voice/speech.
pkg_check_modules(ALSA IMPORTED_TARGET alsa)
if(ALSA_FOUND)
  target_link_libraries(reflecta PUBLIC PkgConfig::ALSA)
  target_compile_definitions(reflecta PRIVATE RF_HAVE_ALSA=1)
endif()
# SDL2: the server's window of rendered images (serve --window); the viewer's window too.
pkg_check_modules(SDL2 REQUIRED IMPORTED_TARGET sdl2)
target_link_libraries(reflecta PRIVATE PkgConfig::SDL2)
# zlib: compressed arrays in the FBX writer.
pkg_check_modules(ZLIB REQUIRED IMPORTED_TARGET zlib)
target_link_libraries(reflecta PUBLIC PkgConfig::ZLIB)
set_target_properties(reflecta PROPERTIES OUTPUT_NAME reflecta)

# ---- the viewer (reflecta view): SDL2 window or EGL surfaceless, OpenGL 3.3 core ----
file(GLOB RF_VIEW_SRCS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/viewer/*.c)
if(RF_VIEW_SRCS)
  pkg_check_modules(EGL REQUIRED IMPORTED_TARGET egl)
  pkg_check_modules(OPENGL REQUIRED IMPORTED_TARGET opengl)
  pkg_check_modules(ASSIMP REQUIRED IMPORTED_TARGET assimp)
  pkg_check_modules(ZLIB REQUIRED IMPORTED_TARGET zlib)
  add_library(reflecta_view STATIC ${RF_VIEW_SRCS})
  target_compile_options(reflecta_view PRIVATE ${RF_WARNINGS})
  target_compile_definitions(reflecta_view PRIVATE RF_VIEW_DATA_DIR="${CMAKE_SOURCE_DIR}/data")
  target_link_libraries(reflecta_view PUBLIC reflecta PkgConfig::SDL2 PkgConfig::EGL
                        PkgConfig::OPENGL PkgConfig::ASSIMP PkgConfig::ZLIB)
endif()

# ---- the command ----
file(GLOB RF_CLI_SRCS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/cli/*.c)
add_executable(reflecta_cli ${RF_CLI_SRCS})
target_compile_options(reflecta_cli PRIVATE ${RF_WARNINGS})
target_link_libraries(reflecta_cli PRIVATE reflecta)
if(TARGET reflecta_view)
  target_link_libraries(reflecta_cli PRIVATE reflecta_view)
endif()
set_target_properties(reflecta_cli PROPERTIES OUTPUT_NAME reflecta
                      RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

# ---- tests, fuzz replay, benches ----
enable_testing()
add_subdirectory(tests)
add_subdirectory(fuzz)
if(EXISTS ${CMAKE_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
# The viewer's test and bench link the viewer library too.
foreach(t test_view bench_view)
  if(TARGET ${t})
    target_link_libraries(${t} PRIVATE reflecta_view)
  endif()
endforeach()
