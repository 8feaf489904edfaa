# brace_assembly: poses, rigid fit, intersection tests, scene/spec input, suggestion, the recursive
# planner, its simulation, plan.json and pictures; and the planner benchmark brace-bench-planner.
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(brace_assembly STATIC geometry.cpp scene_io.cpp suggest.cpp pairing.cpp planner.cpp placements.cpp
            plan_output.cpp plan_motions.cpp render.cpp)
target_include_directories(brace_assembly PUBLIC "${CMAKE_SOURCE_DIR}/include" ${OpenCV_INCLUDE_DIRS})
target_link_libraries(brace_assembly PUBLIC brace_grasp brace_arm brace_calib Eigen3::Eigen yaml-cpp
                      nlohmann_json::nlohmann_json ${OpenCV_LIBS})
target_compile_options(brace_assembly PRIVATE ${BRACE_HOT_OPT})
set(BRACE_MODULE_LIBS ${BRACE_MODULE_LIBS} brace_assembly PARENT_SCOPE)

if(EXISTS "${CMAKE_SOURCE_DIR}/bench/bench_planner.cpp")
  add_executable(brace-bench-planner "${CMAKE_SOURCE_DIR}/bench/bench_planner.cpp")
  set_target_properties(brace-bench-planner PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")
  target_link_libraries(brace-bench-planner PRIVATE brace_assembly)
  target_compile_options(brace-bench-planner PRIVATE ${BRACE_HOT_OPT})
  target_compile_definitions(brace-bench-planner PRIVATE BRACE_ROOT="${CMAKE_SOURCE_DIR}/..")
endif()
