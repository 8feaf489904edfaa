# brace_daemon (the bridge's pieces, tested by test_daemon*.cpp) and braced (host/build/braced).
find_package(yaml-cpp REQUIRED)
add_library(brace_daemon STATIC arm_config.cpp plan_check.cpp plan_ledger.cpp plan_run.cpp fault_text.cpp
            messages.cpp connection.cpp bridge.cpp)
target_include_directories(brace_daemon PUBLIC "${CMAKE_SOURCE_DIR}/include" "${PROTOCOL_GEN}/cpp" ${LCM_INCLUDE})
target_link_libraries(brace_daemon PUBLIC brace_link brace_arm brace_calib lcm yaml-cpp)
set(BRACE_MODULE_LIBS ${BRACE_MODULE_LIBS} brace_daemon PARENT_SCOPE)

add_executable(braced main.cpp)
target_link_libraries(braced PRIVATE brace_daemon)
# liblcm.so lives in the lcm wheel inside .venv: find it there at run time.
get_target_property(BRACE_LCM_SO lcm IMPORTED_LOCATION_RELEASE)
get_filename_component(BRACE_LCM_LIBDIR "${BRACE_LCM_SO}" DIRECTORY)
set_target_properties(braced PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}"
                      BUILD_RPATH "${BRACE_LCM_LIBDIR}" INSTALL_RPATH "${BRACE_LCM_LIBDIR}")
