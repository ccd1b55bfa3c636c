# Finds pivotcpp's system dependencies and wraps each once as a namespaced target, so the rest of
# the build (and an installed pivotcppConfig.cmake) names targets, never variables.
# Included from the top-level CMakeLists.txt and from pivotcppConfig.cmake.
include(CMakeFindDependencyMacro)

find_dependency(Eigen3 3.3 NO_MODULE)
# urdfdom ships no version file: a versioned find_package fails.
find_dependency(urdfdom)
find_dependency(apriltag)
find_dependency(OpenCV COMPONENTS core imgproc calib3d)
find_dependency(orocos_kdl)

# orocos_kdl gives variables only: wrap them once.
if(NOT TARGET pivot::kdl)
  add_library(pivot::kdl INTERFACE IMPORTED)
  find_library(PIVOT_KDL_LIBRARY NAMES ${orocos_kdl_LIBRARIES} orocos-kdl
               HINTS ${orocos_kdl_LIBRARY_DIRS})
  if(NOT PIVOT_KDL_LIBRARY)
    message(FATAL_ERROR "pivotcpp: orocos KDL headers found but not its library; "
                        "install liborocos-kdl-dev")
  endif()
  set_target_properties(pivot::kdl PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${orocos_kdl_INCLUDE_DIRS}"
    INTERFACE_LINK_LIBRARIES "${PIVOT_KDL_LIBRARY};Eigen3::Eigen")
endif()

# OpenCV 4.6 has no OpenCV:: namespace: one interface target for the components we use.
if(NOT TARGET pivot::opencv)
  add_library(pivot::opencv INTERFACE IMPORTED)
  set_target_properties(pivot::opencv PROPERTIES
    INTERFACE_LINK_LIBRARIES "opencv_core;opencv_imgproc;opencv_calib3d")
endif()
