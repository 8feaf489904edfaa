# brace_arm: the arm file and model (data/arm/*.yaml, one parser), top-down IK, joint limits, joint-space plan segments.
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(urdfdom REQUIRED) # Debian liburdfdom-dev: arms described by a URDF
add_library(brace_arm STATIC arm_file.cpp arm_model.cpp cell_file.cpp kinematics.cpp urdf_chain.cpp)
# the generated joint_config_t.hpp: its MAX_JOINTS bounds an arm file
target_include_directories(brace_arm PUBLIC "${CMAKE_SOURCE_DIR}/include" "${PROTOCOL_GEN}/cpp" ${LCM_INCLUDE})
target_include_directories(brace_arm PRIVATE ${urdfdom_INCLUDE_DIRS})
target_link_libraries(brace_arm PUBLIC Eigen3::Eigen yaml-cpp ${urdfdom_LIBRARIES})
set(BRACE_MODULE_LIBS ${BRACE_MODULE_LIBS} brace_arm PARENT_SCOPE)
