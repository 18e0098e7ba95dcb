cmake_minimum_required(VERSION 3.18)
project(spill_hls LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 CONFIG REQUIRED)

# One extension module; each part of the C++ core registers its bindings in it.
file(GLOB SPILL_HLS_BINDINGS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/bindings/*.cpp)
pybind11_add_module(_core MODULE ${SPILL_HLS_BINDINGS})
target_include_directories(_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp)
target_compile_options(_core PRIVATE -O2)
install(TARGETS _core DESTINATION spill_hls)

# The header-only core and hls_templates ship inside the package, so that a
# generated project can build its csim from an installed spill-hls.
install(DIRECTORY cpp/fixed cpp/ap_types DESTINATION spill_hls/include)
install(DIRECTORY hls_templates/ DESTINATION spill_hls/hls_templates)
