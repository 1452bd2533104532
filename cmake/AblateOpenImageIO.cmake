# find_package(OpenImageIO) with Debian 12's packaging slip mended: libopenimageio-dev 2.4
# exports /usr/include/opencv4 although OpenCV is optional and not a dependency of the -dev
# package. Imported targets are directory-scoped, so every directory that finds it calls this.
macro(ablate_find_openimageio)
  find_package(OpenImageIO CONFIG REQUIRED)
  foreach(_ablate_prop INTERFACE_INCLUDE_DIRECTORIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES)
    get_target_property(_ablate_dirs OpenImageIO::OpenImageIO ${_ablate_prop})
    if(_ablate_dirs)
      list(FILTER _ablate_dirs EXCLUDE REGEX "opencv")
      set_target_properties(OpenImageIO::OpenImageIO PROPERTIES ${_ablate_prop} "${_ablate_dirs}")
    endif()
  endforeach()
endmacro()
