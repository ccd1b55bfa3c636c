find_package(GTest REQUIRED)
include(GoogleTest)

# Every tests/cpp/test_<area>.cpp is one executable, linked against the same pivot::core the
# Python extension uses (so a missing symbol fails here, at link time, not at import).
file(GLOB PIVOT_CPP_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${PIVOT_CPP_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE pivot::core GTest::gtest_main pivot_warnings pivot_arch)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endforeach()
