# brace_vision: background models (shading, the default, and the original Gaussian), segmentation, components and contours with normals; the vision
# benchmark brace-bench-vision (brace vs OpenCV MOG2 and KNN on the bundled scenes).
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs highgui videoio video)
add_library(brace_vision STATIC bg_model.cpp bg_model_file.cpp bg_plot.cpp components.cpp image_io.cpp clicks.cpp refine.cpp
            bg_method.cpp shading_light.cpp shading_lookup.cpp shading_model_file.cpp shading_segment.cpp shading_train.cpp)
target_include_directories(brace_vision PUBLIC "${CMAKE_SOURCE_DIR}/include" "${PROTOCOL_GEN}/cpp" ${LCM_INCLUDE} ${OpenCV_INCLUDE_DIRS})
target_link_libraries(brace_vision PUBLIC brace_calib lcm ${OpenCV_LIBS})
target_compile_options(brace_vision PRIVATE ${BRACE_HOT_OPT})
set(BRACE_MODULE_LIBS ${BRACE_MODULE_LIBS} brace_vision PARENT_SCOPE)

add_executable(brace-bench-vision "${CMAKE_SOURCE_DIR}/bench/bench_vision.cpp")
set_target_properties(brace-bench-vision PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")
target_link_libraries(brace-bench-vision PRIVATE brace_vision)
target_compile_definitions(brace-bench-vision PRIVATE BRACE_ROOT="${CMAKE_SOURCE_DIR}/..")
