# ablate::devices — tool devices producing plain ToolState values. Sees the engine only
# through ablate::tool_state. hidapi and libusb are optional: without them the library has the
# scripted mock, recordings and the descriptor tools, and every test not needing them passes.
find_package(nlohmann_json CONFIG REQUIRED)
find_package(PkgConfig)


# Sources without third-party dependencies; the fuzz script compiles these with clang.
set(ABLATE_DEVICES_PARSER_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/src/hid_descriptor.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/hid_files.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/hid_tool.cpp
  CACHE INTERNAL "")

add_library(ablate_devices STATIC
  ${ABLATE_DEVICES_PARSER_SOURCES}
  src/safety.cpp
  src/scripted.cpp
  src/recording.cpp
  src/open.cpp
  src/reconnect.cpp
)
add_library(ablate::devices ALIAS ablate_devices)
target_include_directories(ablate_devices PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# The devices see the engine only through its plain value types: ToolState and the error types.
target_link_libraries(ablate_devices
  PUBLIC ablate::tool_state ablate::error nlohmann_json::nlohmann_json
  PRIVATE ablate_defaults)

set(ABLATE_HAVE_HIDAPI OFF)
set(ABLATE_HAVE_LIBUSB OFF)
if(ABLATE_WITH_HID AND PKG_CONFIG_FOUND)
  pkg_check_modules(HIDAPI IMPORTED_TARGET hidapi-hidraw)
  pkg_check_modules(LIBUSB IMPORTED_TARGET libusb-1.0)
  find_package(Threads REQUIRED)
  if(HIDAPI_FOUND)
    set(ABLATE_HAVE_HIDAPI ON)
    target_sources(ablate_devices PRIVATE src/hid_live.cpp)
    target_link_libraries(ablate_devices PRIVATE PkgConfig::HIDAPI Threads::Threads)
    target_compile_definitions(ablate_devices PUBLIC ABLATE_HAVE_HIDAPI=1)
  endif()
  if(LIBUSB_FOUND)
    set(ABLATE_HAVE_LIBUSB ON)
    target_sources(ablate_devices PRIVATE src/hotplug.cpp)
    target_link_libraries(ablate_devices PRIVATE PkgConfig::LIBUSB)
    target_compile_definitions(ablate_devices PUBLIC ABLATE_HAVE_LIBUSB=1)
  endif()
endif()
set(ABLATE_HAVE_HIDAPI ${ABLATE_HAVE_HIDAPI} PARENT_SCOPE)
set(ABLATE_HAVE_LIBUSB ${ABLATE_HAVE_LIBUSB} PARENT_SCOPE)
if(NOT ABLATE_HAVE_HIDAPI)
  target_sources(ablate_devices PRIVATE src/hid_none.cpp)
endif()
message(STATUS "ablate devices: hidapi ${ABLATE_HAVE_HIDAPI}, libusb ${ABLATE_HAVE_LIBUSB}")
