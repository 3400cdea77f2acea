find_package(GTest REQUIRED)
include(GoogleTest)

# one test binary; every tests/<module>/*_test.cpp is part of it
file(GLOB_RECURSE TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(physface_tests ${TEST_SOURCES})
target_include_directories(physface_tests PRIVATE ${CMAKE_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(physface_tests PRIVATE physface_view physface_session physface_core physface_io physface_render physface_analysis
  GTest::gtest GTest::gtest_main ${OpenCV_LIBS} nlohmann_json::nlohmann_json assimp::assimp GIF::GIF)
target_compile_definitions(physface_tests PRIVATE
  PHYSFACE_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
  PHYSFACE_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/golden"
  PHYSFACE_ASSET_DIR="${CMAKE_SOURCE_DIR}/assets"
  PHYSFACE_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  PHYSFACE_BINARY="$<TARGET_FILE:physface>")
add_dependencies(physface_tests physface)
gtest_discover_tests(physface_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

# the Python API (tests/python, unittest): one CTest case per TestCase class
if(TARGET physface_python)
  foreach(case Equilibrium Render BadInput Stepping Memory Analyze Example)
    add_test(NAME Python.${case} COMMAND ${Python_EXECUTABLE} -m unittest -v test_physface.${case}Test
             WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/python)
    set_tests_properties(Python.${case} PROPERTIES TIMEOUT 600 ENVIRONMENT
      "PYTHONPATH=${CMAKE_BINARY_DIR}/python;PHYSFACE_BINARY=$<TARGET_FILE:physface>;PHYSFACE_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
  endforeach()
endif()
