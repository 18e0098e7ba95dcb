cmake_minimum_required(VERSION 3.18)
project(spill_hls LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 CONFIG REQUIRED)
find_package(Threads REQUIRED)

# One extension module; each part of the C++ core registers its bindings in it.
file(GLOB SPILL_HLS_BINDINGS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/bindings/*.cpp)
pybind11_add_module(_core MODULE ${SPILL_HLS_BINDINGS})
target_include_directories(_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp)
target_link_libraries(_core PRIVATE Threads::Threads)  # the training kernels split sequences over threads
# The emulator's list of ops, generated from the headers in cpp/emulator/ops/ (one per op).
file(GLOB SPILL_HLS_OP_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/emulator/ops/*.hpp)
set(SPILL_HLS_OPS_DIR ${CMAKE_CURRENT_SOURCE_DIR}/cpp/emulator/ops)
set(SPILL_HLS_OPS_OUT ${CMAKE_CURRENT_BINARY_DIR}/generated/emulator/all_ops.hpp)
include(cpp/emulator/ops.cmake)
target_include_directories(_core PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
# An op's float arithmetic may be one source with the generated projects (a plain header of
# hls_templates/firmware); no fused multiply-adds, so every float operation rounds as the csim's
# and the HLS operators' do.
target_include_directories(_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/hls_templates/firmware)
target_compile_options(_core PRIVATE -O2 -ffp-contract=off)
# The training kernels need not round as the csim does (they fit weights, tests compare them with
# torch to float rounding): contraction and full vectorisation there.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/cpp/bindings/training.cpp
  PROPERTIES COMPILE_OPTIONS "-O3;-ffp-contract=fast;-Wno-psabi")
# The version is written once (python/spill_hls/__init__.py); scikit-build-core hands it over.
if(NOT DEFINED SKBUILD_PROJECT_VERSION)
  message(FATAL_ERROR "build the module through pip (scikit-build-core), which passes the version")
endif()
target_compile_definitions(_core PRIVATE SPILL_HLS_VERSION="${SKBUILD_PROJECT_VERSION}")
install(TARGETS _core DESTINATION spill_hls)
# The quantiser alone, for what needs no emulator (spill_hls.fixed, and so the IR): its bindings
# are _core's own (cpp/bindings/fixed.cpp), built a second time into a module of their own.
pybind11_add_module(_fixed MODULE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/fixed_module/module.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/cpp/bindings/fixed.cpp)
target_include_directories(_fixed PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp)
target_compile_options(_fixed PRIVATE -O2 -ffp-contract=off)
target_compile_definitions(_fixed PRIVATE SPILL_HLS_VERSION="${SKBUILD_PROJECT_VERSION}")
install(TARGETS _fixed DESTINATION spill_hls)

# The header-only core and hls_templates ship inside the package, so that a
# generated project can build its csim from an installed spill-hls.
install(DIRECTORY cpp/fixed cpp/ap_types cpp/ac_types DESTINATION spill_hls/include)
install(DIRECTORY hls_templates/ DESTINATION spill_hls/hls_templates)
