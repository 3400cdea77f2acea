cmake_minimum_required(VERSION 3.20)
project(physface VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
option(PHYSFACE_NATIVE "Tune for this machine's CPU (-march=native); off keeps the binary portable" OFF)
option(PHYSFACE_BUILD_TESTS "Build the GoogleTest suite" ON)

add_compile_options(-Wall -Wextra)
# the libraries link into the Python module (a shared object) as well as the executable
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# no errno from sqrt and no trapping floating point: lets g++ vectorise the force loops
add_compile_options(-fno-math-errno -fno-trapping-math)
if(PHYSFACE_NATIVE)
  add_compile_options(-march=native)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(assimp REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio highgui objdetect video)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(benchmark REQUIRED)
find_package(OpenMP)
find_package(dlib REQUIRED)  # Debian libdlib-dev: face detector and landmark predictor (analysis)
find_package(OpenSSL REQUIRED)  # SHA-256 of input files for the rig's provenance
find_package(GIF 5 REQUIRED)     # animated GIF output (giflib)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
# CHOLMOD (SuiteSparse 5, Debian's libsuitesparse-dev ships no CMake config): the static solver's
# supernodal Cholesky factorisation
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)

# where the program finds its data when PHYSFACE_ASSETS is not set
set(PHYSFACE_ASSET_DIR "${CMAKE_CURRENT_SOURCE_DIR}/assets")

# core: the science, Eigen only
file(GLOB_RECURSE CORE_SOURCES CONFIGURE_DEPENDS
  src/core/*.cpp src/mesh/*.cpp src/model/*.cpp src/sim/*.cpp src/muscle/*.cpp src/facs/*.cpp)
add_library(physface_core STATIC ${CORE_SOURCES})
target_include_directories(physface_core PUBLIC include PRIVATE src)
target_link_libraries(physface_core PUBLIC Eigen3::Eigen PRIVATE ${CHOLMOD_LIBRARY})
target_include_directories(physface_core SYSTEM PRIVATE ${CHOLMOD_INCLUDE_DIR})
if(OpenMP_CXX_FOUND)
  target_link_libraries(physface_core PUBLIC OpenMP::OpenMP_CXX)
endif()

# io: files (assimp, toml++, OpenCV image codecs)
file(GLOB_RECURSE IO_SOURCES CONFIGURE_DEPENDS src/io/*.cpp)
add_library(physface_io STATIC ${IO_SOURCES})
target_include_directories(physface_io PUBLIC include PRIVATE src)
target_link_libraries(physface_io PUBLIC physface_core PRIVATE assimp::assimp PkgConfig::TOMLPP
  nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio OpenSSL::Crypto GIF::GIF)
target_compile_definitions(physface_io PRIVATE PHYSFACE_ASSET_DIR="${PHYSFACE_ASSET_DIR}")

# render: off-screen OpenGL through OSMesa
file(GLOB_RECURSE RENDER_SOURCES CONFIGURE_DEPENDS src/render/*.cpp)
add_library(physface_render STATIC ${RENDER_SOURCES})
target_include_directories(physface_render PUBLIC include PRIVATE src)
target_link_libraries(physface_render PUBLIC physface_core PRIVATE PkgConfig::OSMESA opencv_core opencv_imgproc)

# analysis: image potentials, snakes, estimation (OpenCV imgproc)
file(GLOB_RECURSE ANALYSIS_SOURCES CONFIGURE_DEPENDS src/analysis/*.cpp)
add_library(physface_analysis STATIC ${ANALYSIS_SOURCES})
target_include_directories(physface_analysis PUBLIC include PRIVATE src)
target_link_libraries(physface_analysis PUBLIC physface_core ${OpenCV_LIBS} PRIVATE dlib::dlib)

# session: one scene loaded and built (shared by the executable and the tests)
add_library(physface_session STATIC src/app/session.cpp)
target_include_directories(physface_session PUBLIC include PRIVATE src)
target_link_libraries(physface_session PUBLIC physface_core physface_io)

# what the executable and the Python module share: drawing a simulated state (FaceView), output
# files, and the analysis pipeline with its model glue
set(SHARED_APP_SOURCES src/app/face_view.cpp src/app/output_files.cpp src/app/analysis_pipeline.cpp
    src/app/analysis_model.cpp src/app/analysis_io.cpp src/app/face_init.cpp)
add_library(physface_view STATIC ${SHARED_APP_SOURCES})
target_include_directories(physface_view PUBLIC include src)
target_link_libraries(physface_view PUBLIC physface_session physface_render physface_analysis physface_io
  PRIVATE nlohmann_json::nlohmann_json ${OpenCV_LIBS})

# the application
file(GLOB_RECURSE APP_SOURCES CONFIGURE_DEPENDS src/app/*.cpp)
list(REMOVE_ITEM APP_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/app/session.cpp)
foreach(shared ${SHARED_APP_SOURCES})
  list(REMOVE_ITEM APP_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/${shared})
endforeach()
add_executable(physface ${APP_SOURCES})
target_include_directories(physface PRIVATE src)
target_compile_definitions(physface PRIVATE PHYSFACE_VERSION="${PROJECT_VERSION}")
# the panel's arrow keys under HighGUI's Qt backend (src/app/qt_key_tap.cpp; Debian's qtbase5-dev)
find_package(Qt5 COMPONENTS Widgets QUIET)
if(Qt5Widgets_FOUND)
  target_link_libraries(physface PRIVATE Qt5::Widgets)
  target_compile_definitions(physface PRIVATE PHYSFACE_QT_KEYS)
else()
  message(STATUS "physface panel: Qt5 development files not found (qtbase5-dev); the window's arrow keys may not reach it")
endif()
target_link_libraries(physface PRIVATE physface_view physface_session physface_core physface_io physface_render physface_analysis
  CLI11::CLI11 nlohmann_json::nlohmann_json PkgConfig::TOMLPP benchmark::benchmark ${OpenCV_LIBS})

# bench/: the baselines `physface bench` measures against (plain reference RK2, float vs double
# solver, Bullet btSoftBody); compiled into the executable's bench only, not into the libraries
option(PHYSFACE_WITH_BULLET "Build the Bullet btSoftBody baseline of physface bench when Bullet is found" ON)
add_library(physface_bench_baselines STATIC bench/plain_reference.cpp bench/precision.cpp bench/bullet_baseline.cpp)
target_include_directories(physface_bench_baselines PUBLIC bench)
target_link_libraries(physface_bench_baselines PUBLIC physface_core)
if(PHYSFACE_WITH_BULLET)
  pkg_check_modules(BULLET IMPORTED_TARGET bullet)
endif()
if(BULLET_FOUND)
  target_link_libraries(physface_bench_baselines PRIVATE PkgConfig::BULLET)
  target_compile_definitions(physface_bench_baselines PRIVATE PHYSFACE_HAVE_BULLET)
  message(STATUS "physface bench: Bullet ${BULLET_VERSION} btSoftBody baseline enabled")
else()
  message(STATUS "physface bench: Bullet not found (Debian: libbullet-dev), the btSoftBody baseline is skipped")
endif()
target_link_libraries(physface PRIVATE physface_bench_baselines)

# the Python module, `import physface` (pybind11; Debian's pybind11-dev, python3-dev, python3-numpy),
# built into build/python against Debian's interpreter, the one python3-numpy is installed for
option(PHYSFACE_PYTHON "Build the Python module into build/python" ON)
if(PHYSFACE_PYTHON)
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.6 CONFIG REQUIRED)
  pybind11_add_module(physface_python MODULE NO_EXTRAS src/python/physface_module.cpp)  # no LTO: a warning-free build
  set_target_properties(physface_python PROPERTIES CXX_VISIBILITY_PRESET hidden)
  set_target_properties(physface_python PROPERTIES OUTPUT_NAME physface
                        LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
  target_include_directories(physface_python PRIVATE src)
  target_compile_definitions(physface_python PRIVATE PHYSFACE_VERSION="${PROJECT_VERSION}")
  target_link_libraries(physface_python PRIVATE physface_view physface_session physface_core physface_io physface_render
    physface_analysis ${OpenCV_LIBS})
  # the interpreter the module is for, read by scripts/python
  file(WRITE ${CMAKE_BINARY_DIR}/python/INTERPRETER "${Python_EXECUTABLE}\n")
endif()

if(PHYSFACE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
