# Compiler flags live in INTERFACE targets, never directory-wide.
add_library(ablate_warnings INTERFACE)
add_library(ablate::warnings ALIAS ablate_warnings)
target_compile_options(ablate_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
                                 -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
                                 -Wdouble-promotion -Wformat=2 -Wimplicit-fallthrough>)

add_library(ablate_sanitize INTERFACE)
add_library(ablate::sanitize ALIAS ablate_sanitize)
if(ABLATE_SANITIZE)
  target_compile_options(ablate_sanitize INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                                                   -fno-sanitize-recover=undefined)
  target_link_options(ablate_sanitize INTERFACE -fsanitize=address,undefined)
endif()

# Everything the project compiles links both.
add_library(ablate_defaults INTERFACE)
target_link_libraries(ablate_defaults INTERFACE ablate_warnings ablate_sanitize)
