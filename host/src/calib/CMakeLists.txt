# brace_calib: camera <-> table maps (bilinear, homography), their versioned file, atomic file writes.
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json REQUIRED)
add_library(brace_calib STATIC calib.cpp calib_file.cpp calib_marks.cpp atomic_file.cpp)
target_include_directories(brace_calib PUBLIC "${CMAKE_SOURCE_DIR}/include")
target_link_libraries(brace_calib PUBLIC Eigen3::Eigen yaml-cpp nlohmann_json::nlohmann_json)
set(BRACE_MODULE_LIBS ${BRACE_MODULE_LIBS} brace_calib PARENT_SCOPE)
