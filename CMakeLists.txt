cmake_minimum_required(VERSION 3.18)
project(handshape VERSION 0.1.0 LANGUAGES C CXX)

# C11 for the library; C++17 only in the adapter files over C++ dependencies.
set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(HS_WERROR "Treat warnings as errors" OFF)
option(HS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(HS_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(HS_BUILD_TESTS "Build the tests" ON)

set(HS_WARN -Wall -Wextra -Wshadow -Wno-unused-parameter)
if(HS_WERROR)
  list(APPEND HS_WARN -Werror)
endif()
if(HS_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# ---- dependencies -----------------------------------------------------------
find_package(Threads REQUIRED)
find_package(Ceres 2.1 REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(PNG REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
# Debian's OpenSubdivConfig imports static libraries the package does not ship,
# so the library is found by hand (platform-facts.md).
find_path(OSD_INCLUDE_DIR opensubdiv/version.h REQUIRED)
find_library(OSD_CPU_LIBRARY osdCPU REQUIRED)
add_library(hs_opensubdiv INTERFACE)
target_include_directories(hs_opensubdiv INTERFACE ${OSD_INCLUDE_DIR})
target_link_libraries(hs_opensubdiv INTERFACE ${OSD_CPU_LIBRARY})
find_path(NANOFLANN_INCLUDE_DIR nanoflann.hpp REQUIRED)
find_path(JANSSON_INCLUDE_DIR jansson.h REQUIRED)
find_library(JANSSON_LIBRARY jansson REQUIRED)

# ---- the library ------------------------------------------------------------
file(GLOB HS_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/core/src/*.c ${CMAKE_SOURCE_DIR}/core/src/*.cpp)
# Development aid: leave out files matching a regex (e.g. work in progress).
set(HS_SOURCE_EXCLUDE "" CACHE STRING "Regex of library/CLI/test sources to leave out of the build")
if(HS_SOURCE_EXCLUDE)
  list(FILTER HS_SOURCES EXCLUDE REGEX "${HS_SOURCE_EXCLUDE}")
endif()
add_library(hs_objects OBJECT ${HS_SOURCES})
target_include_directories(hs_objects PUBLIC ${CMAKE_SOURCE_DIR}/core/include
                                      PRIVATE ${CMAKE_SOURCE_DIR}/core/src ${NANOFLANN_INCLUDE_DIR}
                                              ${JANSSON_INCLUDE_DIR})
target_compile_options(hs_objects PRIVATE ${HS_WARN})
set_target_properties(hs_objects PROPERTIES C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden
                                            VISIBILITY_INLINES_HIDDEN ON)
target_link_libraries(hs_objects PUBLIC hs_opensubdiv Ceres::ceres TinyGLTF::TinyGLTF PNG::PNG
                                        Eigen3::Eigen ${JANSSON_LIBRARY} Threads::Threads m)

# The shared library exports only hs_* (version script), and keeps the static
# dependencies' symbols out of its ABI.
add_library(handshape SHARED $<TARGET_OBJECTS:hs_objects>)
target_include_directories(handshape PUBLIC ${CMAKE_SOURCE_DIR}/core/include)
target_link_libraries(handshape PRIVATE hs_objects)
target_link_options(handshape PRIVATE -Wl,--version-script=${CMAKE_SOURCE_DIR}/core/exports.map
                    -Wl,--exclude-libs,ALL -Wl,--no-undefined)
set_target_properties(handshape PROPERTIES LINK_DEPENDS ${CMAKE_SOURCE_DIR}/core/exports.map
                                           VERSION ${PROJECT_VERSION} SOVERSION 0)

# A static archive of the same objects lets the unit tests reach internal
# functions (hs__*) that the shared library hides.
add_library(handshape_internal STATIC $<TARGET_OBJECTS:hs_objects>)
target_include_directories(handshape_internal PUBLIC ${CMAKE_SOURCE_DIR}/core/include
                                                     ${CMAKE_SOURCE_DIR}/core/src)
target_link_libraries(handshape_internal PUBLIC hs_objects)

# ---- command-line tool ------------------------------------------------------
file(GLOB HS_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/core/cli/*.c)
if(HS_SOURCE_EXCLUDE)
  list(FILTER HS_CLI_SOURCES EXCLUDE REGEX "${HS_SOURCE_EXCLUDE}")
endif()
add_executable(handshape_cli ${HS_CLI_SOURCES})
set_target_properties(handshape_cli PROPERTIES OUTPUT_NAME handshape
                                               BUILD_RPATH "$ORIGIN" INSTALL_RPATH "$ORIGIN/../lib")
target_compile_options(handshape_cli PRIVATE ${HS_WARN})
target_link_libraries(handshape_cli PRIVATE handshape m)

# ---- benchmarks (programs, not tests) ---------------------------------------
file(GLOB HS_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/bench/bench_*.c)
if(HS_SOURCE_EXCLUDE)
  list(FILTER HS_BENCH_SOURCES EXCLUDE REGEX "${HS_SOURCE_EXCLUDE}")
endif()
foreach(src ${HS_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE ${HS_WARN})
  target_link_libraries(${name} PRIVATE handshape_internal)
endforeach()

# ---- tests ------------------------------------------------------------------
if(HS_BUILD_TESTS)
  enable_testing()
  file(GLOB HS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/unit/test_*.c ${CMAKE_SOURCE_DIR}/tests/unit/test_*.cpp)
  if(HS_SOURCE_EXCLUDE)
    list(FILTER HS_TEST_SOURCES EXCLUDE REGEX "${HS_SOURCE_EXCLUDE}")
  endif()
  foreach(src ${HS_TEST_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_compile_options(${name} PRIVATE ${HS_WARN})
    target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/tests/unit)
    target_link_libraries(${name} PRIVATE handshape_internal)
    add_test(NAME ${name} COMMAND ${name} WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
    # a hang is a failure, well inside CI's limit (the slowest test takes
    # ~35 s under ASan)
    set_tests_properties(${name} PROPERTIES TIMEOUT 900)
  endforeach()
  # The CLI names a bad option and its value (and writes nothing)
  foreach(bad "keypoint-outliers;101;must be 0..100 \\(percent\\), got 101"
              "keypoint-outliers;abc;expects an integer, got 'abc'"
              "skin-smoothing;51;must be 0..50 \\(passes\\), got 51"
              "skin-smoothing;-1;must be 0..50 \\(passes\\), got -1"
              "view-spread;0;must be in \\(0, 360\\] \\(degrees\\), got 0"
              "view-spread;400;must be in \\(0, 360\\] \\(degrees\\), got 400"
              "view-spread;abc;expects a number, got 'abc'"
              "factored-shapes;1.5;must be in \\[0, 1\\] \\(the detail\\), got 1.5"
              "factored-shapes;-0.1;must be in \\[0, 1\\] \\(the detail\\), got -0.1"
              "factored-shapes;x;expects a number, got 'x'")
    list(GET bad 0 option)
    list(GET bad 1 value)
    list(GET bad 2 message)
    add_test(NAME cli_synth_${option}_${value}
             COMMAND handshape_cli synth ${CMAKE_BINARY_DIR}/cli_bad_synth --${option} ${value})
    set_tests_properties(cli_synth_${option}_${value} PROPERTIES
                         PASS_REGULAR_EXPRESSION "--${option} ${message}")
  endforeach()
  # A command without what it needs says what is missing (then its usage)
  foreach(missing "fit_no_model;fit;the model \\(MODEL.hsm or --template\\) is missing"
                  "fit_no_scan;fit x.hsm;a scan \\(SCAN.json\\) is missing"
                  "fit_no_out;fit x.hsm a.json;--out HAND.glb is missing"
                  "learn_no_data;learn;the DATASET folder is missing"
                  "learn_no_out;learn data;--out MODEL.hsm is missing"
                  "info_no_model;info;MODEL.hsm is missing"
                  "template_bad_pose;template --pose wave;unknown pose 'wave' \\(known: rest, fist, point, spread\\)")
    list(GET missing 0 name)
    list(GET missing 1 args)
    list(GET missing 2 message)
    separate_arguments(args)
    add_test(NAME cli_${name} COMMAND handshape_cli ${args})
    set_tests_properties(cli_${name} PROPERTIES PASS_REGULAR_EXPRESSION "${message}")
  endforeach()
  # The public ABI: only hs_* symbols are exported from libhandshape.so.
  add_test(NAME exported_symbols
           COMMAND ${CMAKE_SOURCE_DIR}/tests/check_exports.sh $<TARGET_FILE:handshape>)
endif()
