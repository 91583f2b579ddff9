# Included through CMAKE_PROJECT_INCLUDE by tools/build_interfaces.py when exucobot_interfaces is
# built against the ROS 2 Jazzy PyPI wheels (never on a real Jazzy install).
#
# The wheels' exported CMake targets name include directories of the machine they were built on
# (/opt/python/cp311-cp311/include/python3.11, <their site-packages>/numpy/_core/include). CMake
# refuses to generate with a non-existent INTERFACE_INCLUDE_DIRECTORIES entry. At the end of the
# configure step, every imported target's missing entries are mapped to this machine's Python and
# NumPy include directories; any other missing entry stops the build with its name.

if(NOT DEFINED EXUCOBOT_PYTHON_INCLUDE_DIR OR NOT DEFINED EXUCOBOT_NUMPY_INCLUDE_DIR)
  message(FATAL_ERROR "wheel_export_fixes.cmake needs EXUCOBOT_PYTHON_INCLUDE_DIR and EXUCOBOT_NUMPY_INCLUDE_DIR")
endif()

function(_exucobot_fix_wheel_exports)
  get_property(_targets DIRECTORY "${CMAKE_SOURCE_DIR}" PROPERTY IMPORTED_TARGETS)
  set(_fixed 0)
  foreach(_target IN LISTS _targets)
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT _dirs)
      continue()
    endif()
    set(_new_dirs "")
    set(_changed FALSE)
    foreach(_dir IN LISTS _dirs)
      if(_dir MATCHES "^\\$<" OR EXISTS "${_dir}")
        list(APPEND _new_dirs "${_dir}")
      elseif(_dir MATCHES "/include/python3\\.[0-9]+$")
        list(APPEND _new_dirs "${EXUCOBOT_PYTHON_INCLUDE_DIR}")
        set(_changed TRUE)
      elseif(_dir MATCHES "/numpy/(_core|core)/include$")
        list(APPEND _new_dirs "${EXUCOBOT_NUMPY_INCLUDE_DIR}")
        set(_changed TRUE)
      else()
        message(FATAL_ERROR "imported target ${_target} names a missing include directory "
                            "${_dir} that wheel_export_fixes.cmake does not know how to map")
      endif()
    endforeach()
    if(_changed)
      list(REMOVE_DUPLICATES _new_dirs)
      set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_new_dirs}")
      math(EXPR _fixed "${_fixed} + 1")
    endif()
  endforeach()
  message(STATUS "exucobot: remapped build-machine include paths of ${_fixed} imported wheel targets")
endfunction()

cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _exucobot_fix_wheel_exports)
