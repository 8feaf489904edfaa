# brace_learn: libsvm datasets, svm-scale scaling, the RBF SVM (libsvm), cross-validation, grid search.
find_package(nlohmann_json REQUIRED)
add_library(brace_learn STATIC dataset.cpp scaling.cpp model.cpp cross_validation.cpp)
target_include_directories(brace_learn PUBLIC "${CMAKE_SOURCE_DIR}/include")
target_link_libraries(brace_learn PUBLIC svm brace_calib nlohmann_json::nlohmann_json)
target_compile_options(brace_learn PRIVATE ${BRACE_HOT_OPT})
set(BRACE_MODULE_LIBS ${BRACE_MODULE_LIBS} brace_learn PARENT_SCOPE)
