# cairn-bench-frontend: our detect+describe against OpenCV's ORB on the EuRoC and KITTI frames, and the KITTI 07
# track through the ground chain (cairn-convert, cairn-slam, cairn-eval) when those tools are built.
cairn_add_bench(frontend SOURCES frontend_bench.cpp DEPS cairn_vision cairn_test_support OPENCV)
if(TARGET cairn-bench-frontend AND TARGET cairn-slam AND TARGET cairn-convert AND TARGET cairn-eval)
  target_compile_definitions(cairn-bench-frontend PRIVATE CAIRN_CONVERT="$<TARGET_FILE:cairn-convert>"
    CAIRN_SLAM="$<TARGET_FILE:cairn-slam>" CAIRN_EVAL="$<TARGET_FILE:cairn-eval>")
  add_dependencies(cairn-bench-frontend cairn-convert cairn-slam cairn-eval)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC 12's std::regex "may be used uninitialized" false positive (as in tests/integration/rover_slam).
    target_compile_options(cairn-bench-frontend PRIVATE -Wno-maybe-uninitialized)
  endif()
endif()
