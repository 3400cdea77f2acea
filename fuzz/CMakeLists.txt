# The libFuzzer harnesses, a project of their own because they need clang (libFuzzer) and build the
# project's libraries instrumented (coverage, AddressSanitizer, UndefinedBehaviorSanitizer).
# Configured and run by scripts/fuzz; not part of the main build. docs/robustness.md explains them.
cmake_minimum_required(VERSION 3.20)
project(physface_fuzz CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

set(ROOT ${CMAKE_CURRENT_SOURCE_DIR}/..)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
set(SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=all)
# everything compiled here carries coverage and the sanitizers; only the harnesses link libFuzzer
add_compile_options(-fsanitize=fuzzer-no-link ${SANITIZE} -g -O1)
add_link_options(${SANITIZE})

# the project's own libraries, built only as far as the harnesses need them
set(PHYSFACE_BUILD_TESTS OFF CACHE BOOL "" FORCE)
set(PHYSFACE_PYTHON OFF CACHE BOOL "" FORCE)
set(PHYSFACE_WITH_BULLET OFF CACHE BOOL "" FORCE)
add_subdirectory(${ROOT} physface EXCLUDE_FROM_ALL)

# mesh import: the readers and checks alone (fast to build, thousands of runs a second)
add_executable(fuzz_mesh mesh_fuzz.cpp
  ${ROOT}/src/io/ply_reader.cpp ${ROOT}/src/io/obj_reader.cpp ${ROOT}/src/io/raw_mesh.cpp ${ROOT}/src/mesh/tri_mesh.cpp)
target_include_directories(fuzz_mesh PRIVATE ${ROOT}/include ${ROOT}/src)
target_link_libraries(fuzz_mesh PRIVATE Eigen3::Eigen)

# the TOML loaders (scene, muscles, FACS, animation scripts, batch files) and the panel's commands
foreach(name scene muscles facs timeline batch)
  add_executable(fuzz_${name} ${name}_fuzz.cpp)
  target_link_libraries(fuzz_${name} PRIVATE physface_session physface_io)
endforeach()
add_executable(fuzz_panel panel_fuzz.cpp ${ROOT}/src/app/panel.cpp ${ROOT}/src/app/output_files.cpp)
target_include_directories(fuzz_panel PRIVATE ${ROOT}/src)
target_link_libraries(fuzz_panel PRIVATE physface_session physface_render physface_io)

foreach(name mesh scene muscles facs timeline batch panel)
  target_compile_options(fuzz_${name} PRIVATE -Wall -Wextra)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endforeach()
