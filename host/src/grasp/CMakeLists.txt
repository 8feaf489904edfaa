# brace_grasp: grasp contours, the 9 (and extended) features, the exhaustive and pruned grasp search.
find_package(Eigen3 REQUIRED NO_MODULE)
add_library(brace_grasp STATIC contour.cpp features.cpp search.cpp)
target_include_directories(brace_grasp PUBLIC "${CMAKE_SOURCE_DIR}/include")
target_link_libraries(brace_grasp PUBLIC brace_learn Eigen3::Eigen)
target_compile_options(brace_grasp PRIVATE ${BRACE_HOT_OPT})
set(BRACE_MODULE_LIBS ${BRACE_MODULE_LIBS} brace_grasp PARENT_SCOPE)
