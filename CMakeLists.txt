cmake_minimum_required(VERSION 3.25)
project(Ablate VERSION 0.1.0 LANGUAGES C CXX)  # C: ITK's package config probes HDF5 with a C compiler

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(ABLATE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ABLATE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(ABLATE_BUILD_BENCHMARKS "Build the Google Benchmark executables" ON)
option(ABLATE_WITH_HID "Build the hidapi/libusb device backends when the libraries are found" ON)
option(ABLATE_WITH_VIEWER "Build the GLFW viewer when GLFW and OpenGL are found" ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(AblateTargets)

# Where the shared test data lives (../shared beside the checkout, as on CI).
set(ABLATE_SHARED_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared" CACHE PATH "Shared test data folder")

add_subdirectory(engine)
add_subdirectory(devices)
add_subdirectory(app)

if(ABLATE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
