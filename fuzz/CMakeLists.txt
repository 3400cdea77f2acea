# The fuzz harness for mesh import, a project of its own because it needs clang (libFuzzer) and
# builds only the readers it fuzzes. Configured and run by scripts/fuzz; not part of the main build.
cmake_minimum_required(VERSION 3.20)
project(physface_fuzz CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

set(ROOT ${CMAKE_CURRENT_SOURCE_DIR}/..)
add_executable(fuzz_mesh mesh_fuzz.cpp
  ${ROOT}/src/io/ply_reader.cpp ${ROOT}/src/io/obj_reader.cpp ${ROOT}/src/io/raw_mesh.cpp ${ROOT}/src/mesh/tri_mesh.cpp)
target_include_directories(fuzz_mesh PRIVATE ${ROOT}/include ${ROOT}/src)
target_link_libraries(fuzz_mesh PRIVATE Eigen3::Eigen)
set(SANITIZE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all)
target_compile_options(fuzz_mesh PRIVATE ${SANITIZE} -g -O1 -Wall -Wextra)
target_link_options(fuzz_mesh PRIVATE ${SANITIZE})
