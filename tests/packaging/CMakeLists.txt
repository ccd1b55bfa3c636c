# Installs pivotcpp to a temporary prefix, then configures, builds and runs the outside consumer
# in tests/packaging/consumer against it (find_package(pivotcpp CONFIG) + pivot::core).
add_test(NAME packaging.find_package_consumer
  COMMAND ${CMAKE_COMMAND}
    -DPIVOT_BUILD_DIR=${PROJECT_BINARY_DIR}
    -DPIVOT_CONSUMER_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DPIVOT_WORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/work
    -DPIVOT_GENERATOR=${CMAKE_GENERATOR}
    -DPIVOT_MAKE_PROGRAM=${CMAKE_MAKE_PROGRAM}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.cmake)
set_tests_properties(packaging.find_package_consumer PROPERTIES TIMEOUT 600)
