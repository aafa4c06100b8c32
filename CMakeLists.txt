cmake_minimum_required(VERSION 3.18...3.31)
project(quadrobust VERSION 0.1.0 LANGUAGES CXX)

# Development builds (plain `cmake`) build the GoogleTest suite; `pip install .`
# (scikit-build-core defines SKBUILD) builds only the Python extension.
if(DEFINED SKBUILD)
  set(_qr_dev_default OFF)
else()
  set(_qr_dev_default ON)
endif()
option(QUADROBUST_BUILD_TESTS "Build the GoogleTest suite and register it with CTest" ${_qr_dev_default})
option(QUADROBUST_BUILD_PYTHON "Build the pybind11 extension quadrobust._core" ON)
option(QUADROBUST_BUILD_BENCHMARKS "Build the benchmark programs" ${_qr_dev_default})

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# ---- sanitizers: -DQUADROBUST_SANITIZE="address;undefined" ----
# AddressSanitizer and UndefinedBehaviorSanitizer for the core, the tests and the
# benchmarks; a UBSan finding aborts the program (-fno-sanitize-recover), so it fails the
# test that hit it. The allocation-count tests count through the sanitizer's own malloc
# hooks there (tests/cpp/counting_allocator.hpp). Use a build tree of its own:
#   cmake -S . -B build/asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
#         -DQUADROBUST_SANITIZE="address;undefined" -DQUADROBUST_BUILD_PYTHON=OFF
#   cmake --build build/asan && ctest --test-dir build/asan
set(QUADROBUST_SANITIZE "" CACHE STRING
    "Sanitizers for every target: a list of address and undefined, e.g. \"address;undefined\" (empty: none)")
if(QUADROBUST_SANITIZE)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    message(FATAL_ERROR "QUADROBUST_SANITIZE needs GCC or Clang (the compiler is ${CMAKE_CXX_COMPILER_ID})")
  endif()
  foreach(_qr_sanitizer IN LISTS QUADROBUST_SANITIZE)
    if(NOT _qr_sanitizer MATCHES "^(address|undefined)$")
      message(FATAL_ERROR "QUADROBUST_SANITIZE (\"${QUADROBUST_SANITIZE}\"): \"${_qr_sanitizer}\" is not "
                          "supported; use address and/or undefined, e.g. -DQUADROBUST_SANITIZE=\"address;undefined\"")
    endif()
  endforeach()
  list(JOIN QUADROBUST_SANITIZE "," _qr_sanitizers)
  add_compile_options(-fsanitize=${_qr_sanitizers} -fno-sanitize-recover=all -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=${_qr_sanitizers})
endif()

# ---- system dependencies (Debian packages named in every failure message) ----
find_package(Eigen3 3.4 CONFIG QUIET)
if(NOT TARGET Eigen3::Eigen)
  message(FATAL_ERROR "quadrobust needs Eigen >= 3.4. On Debian/Ubuntu: sudo apt-get install libeigen3-dev")
endif()

# Debian ships the C API (NLopt::nlopt, package libnlopt-dev) and the C++ API
# (NLopt::nlopt_cxx, package libnlopt-cxx-dev) as separate CMake packages; other
# distributions export a single NLopt::nlopt that contains both. Take whichever exists.
find_package(NLopt CONFIG QUIET NAMES nlopt_cxx NLopt nlopt)
if(TARGET NLopt::nlopt_cxx)
  set(QUADROBUST_NLOPT_TARGET NLopt::nlopt_cxx)
elseif(TARGET NLopt::nlopt)
  set(QUADROBUST_NLOPT_TARGET NLopt::nlopt)
else()
  message(FATAL_ERROR "quadrobust needs NLopt with its C++ API. On Debian/Ubuntu: sudo apt-get install libnlopt-cxx-dev")
endif()

# ---- the C++ core: a static, position-independent library ----
file(GLOB_RECURSE QUADROBUST_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/cpp/src/*.cpp)
add_library(quadrobust_core STATIC ${QUADROBUST_SOURCES})
add_library(quadrobust::core ALIAS quadrobust_core)
target_include_directories(quadrobust_core PUBLIC ${PROJECT_SOURCE_DIR}/cpp/include)
target_link_libraries(quadrobust_core PUBLIC Eigen3::Eigen ${QUADROBUST_NLOPT_TARGET})
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(quadrobust_core PRIVATE -Wall -Wextra -Wpedantic)
  set(QUADROBUST_WARNINGS -Wall -Wextra)
endif()
# -O3 in Release (CMake's default Release flags are -O3 -DNDEBUG for GCC/Clang).

# ---- Python extension ----
if(QUADROBUST_BUILD_PYTHON)
  find_package(Python 3.10 COMPONENTS Interpreter Development.Module REQUIRED)
  find_package(pybind11 CONFIG QUIET)
  if(NOT pybind11_FOUND)
    execute_process(COMMAND ${Python_EXECUTABLE} -m pybind11 --cmakedir
                    OUTPUT_VARIABLE _pybind11_dir OUTPUT_STRIP_TRAILING_WHITESPACE
                    RESULT_VARIABLE _pybind11_rc ERROR_QUIET)
    if(_pybind11_rc EQUAL 0)
      find_package(pybind11 CONFIG QUIET PATHS ${_pybind11_dir} NO_DEFAULT_PATH)
    endif()
  endif()
  if(NOT pybind11_FOUND)
    message(FATAL_ERROR "quadrobust needs pybind11 >= 2.12: pip install pybind11 (pip install . brings it)")
  endif()
  file(GLOB QUADROBUST_BINDING_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bindings/*.cpp)
  pybind11_add_module(_core ${QUADROBUST_BINDING_SOURCES})
  target_include_directories(_core PRIVATE ${PROJECT_SOURCE_DIR}/bindings)
  target_link_libraries(_core PRIVATE quadrobust::core)
  target_compile_options(_core PRIVATE ${QUADROBUST_WARNINGS})
  # ---- provenance of _core: build_info() in bindings/common.cpp (begin) ----
  # The compiler, the build type and the git commit of the source checkout (with whether
  # tracked files differed from it), measured at configure time. Outside a checkout of
  # this very project (a source tree unpacked inside some other repository included) the
  # commit is empty and build_info() says None. A commit or checkout moves .git/HEAD or
  # its reflog, which re-runs the configure step on the next build; the definitions sit
  # on common.cpp alone, so nothing else recompiles.
  set(_qr_git_commit "")
  set(_qr_git_dirty "")
  find_package(Git QUIET)
  if(GIT_FOUND)
    execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --show-toplevel
                    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} RESULT_VARIABLE _qr_git_rc
                    OUTPUT_VARIABLE _qr_git_top OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    get_filename_component(_qr_source_real "${PROJECT_SOURCE_DIR}" REALPATH)
    if(_qr_git_rc EQUAL 0)
      get_filename_component(_qr_git_top "${_qr_git_top}" REALPATH)
    endif()
    if(_qr_git_rc EQUAL 0 AND _qr_git_top STREQUAL _qr_source_real)
      execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                      OUTPUT_VARIABLE _qr_git_commit OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
      # --no-optional-locks: status must not rewrite the index another git process may hold.
      execute_process(COMMAND ${GIT_EXECUTABLE} --no-optional-locks status --porcelain
                              --untracked-files=no
                      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} RESULT_VARIABLE _qr_status_rc
                      OUTPUT_VARIABLE _qr_status ERROR_QUIET)
      if(_qr_status_rc EQUAL 0)
        if(_qr_status STREQUAL "")
          set(_qr_git_dirty 0)
        else()
          set(_qr_git_dirty 1)
        endif()
      endif()
      execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --absolute-git-dir
                      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                      OUTPUT_VARIABLE _qr_git_dir OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
      foreach(_qr_file HEAD logs/HEAD)
        if(EXISTS "${_qr_git_dir}/${_qr_file}")
          set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${_qr_git_dir}/${_qr_file}")
        endif()
      endforeach()
    endif()
  endif()
  set_property(SOURCE ${PROJECT_SOURCE_DIR}/bindings/common.cpp APPEND PROPERTY COMPILE_DEFINITIONS
               QUADROBUST_GIT_COMMIT="${_qr_git_commit}" QUADROBUST_GIT_DIRTY="${_qr_git_dirty}"
               QUADROBUST_BUILD_COMPILER_ID="${CMAKE_CXX_COMPILER_ID}"
               QUADROBUST_BUILD_COMPILER_VERSION="${CMAKE_CXX_COMPILER_VERSION}"
               QUADROBUST_BUILD_TYPE="$<CONFIG>")
  # ---- provenance of _core (end) ----
  if(DEFINED SKBUILD)
    install(TARGETS _core LIBRARY DESTINATION quadrobust)
  else()
    # Development layout: build/<dir>/python/quadrobust holds _core next to links to
    # the pure-Python sources, so `PYTHONPATH=build/<dir>/python` imports the package.
    set(_dev_pkg ${CMAKE_BINARY_DIR}/python/quadrobust)
    file(MAKE_DIRECTORY ${_dev_pkg})
    set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${_dev_pkg})
    file(GLOB _py_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/python/quadrobust/*.py
         ${PROJECT_SOURCE_DIR}/python/quadrobust/*.pyi ${PROJECT_SOURCE_DIR}/python/quadrobust/py.typed)
    foreach(_py ${_py_sources})
      get_filename_component(_name ${_py} NAME)
      file(CREATE_LINK ${_py} ${_dev_pkg}/${_name} SYMBOLIC)
    endforeach()
  endif()
endif()

# ---- C++ tests ----
if(QUADROBUST_BUILD_TESTS)
  find_package(GTest CONFIG QUIET)
  if(NOT TARGET GTest::gtest_main)
    find_package(GTest QUIET)
  endif()
  if(NOT TARGET GTest::gtest_main)
    message(FATAL_ERROR "QUADROBUST_BUILD_TESTS needs GoogleTest. On Debian/Ubuntu: sudo apt-get install libgtest-dev")
  endif()
  enable_testing()
  include(GoogleTest)
  # One executable per area (tests/cpp/<area>/*_test.cpp), so an area can be
  # built and run on its own: quadrobust_<area>_tests.
  file(GLOB _test_areas LIST_DIRECTORIES true ${PROJECT_SOURCE_DIR}/tests/cpp/*)
  foreach(_area_dir ${_test_areas})
    file(GLOB _area_sources CONFIGURE_DEPENDS ${_area_dir}/*_test.cpp)
    if(_area_sources)
      get_filename_component(_area ${_area_dir} NAME)
      add_executable(quadrobust_${_area}_tests ${_area_sources})
      target_link_libraries(quadrobust_${_area}_tests PRIVATE quadrobust::core GTest::gtest_main)
      target_include_directories(quadrobust_${_area}_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/cpp)
      target_compile_options(quadrobust_${_area}_tests PRIVATE ${QUADROBUST_WARNINGS})
      gtest_discover_tests(quadrobust_${_area}_tests DISCOVERY_TIMEOUT 60)
    endif()
  endforeach()
endif()

# ---- benchmarks (programs that print figures, not timed tests) ----
if(QUADROBUST_BUILD_BENCHMARKS)
  file(GLOB QUADROBUST_BENCH_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/cpp/bench/*.cpp)
  foreach(_bench ${QUADROBUST_BENCH_SOURCES})
    get_filename_component(_name ${_bench} NAME_WE)
    add_executable(${_name} ${_bench})
    target_link_libraries(${_name} PRIVATE quadrobust::core)
    target_compile_options(${_name} PRIVATE ${QUADROBUST_WARNINGS})
  endforeach()
endif()
