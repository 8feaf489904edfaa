# `brace`, the host CLI. Subcommands live in one file each (cmd_<name>.cpp) and register in main.cpp.
file(GLOB CLI_SRC CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
add_executable(brace ${CLI_SRC})
target_include_directories(brace PRIVATE "${CMAKE_SOURCE_DIR}/include" "${PROTOCOL_GEN}/cpp" "${PROTOCOL_GEN}/c" ${LCM_INCLUDE})
set_target_properties(brace PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")
target_link_libraries(brace PRIVATE ${BRACE_MODULE_LIBS})
