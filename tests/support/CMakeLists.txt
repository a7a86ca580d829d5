# Test support: shared-data lookup, the allocation guard and fakes used across the test suites.
add_library(cairn_test_support STATIC src/shared_data.cpp)
target_include_directories(cairn_test_support PUBLIC include)
target_link_libraries(cairn_test_support PUBLIC cairn_flags cairn_source_dir GTest::gtest)

# The allocation guard replaces malloc & co. for the whole test process, so it is an OBJECT library: its
# definitions must be linked into the executable itself, never left behind in an archive.
add_library(cairn_alloc_guard OBJECT src/alloc_guard.cpp)
target_include_directories(cairn_alloc_guard PUBLIC include)
target_link_libraries(cairn_alloc_guard PUBLIC cairn_flags GTest::gtest)
if(CAIRN_SANITIZE)
  target_compile_definitions(cairn_alloc_guard PUBLIC CAIRN_ALLOC_GUARD_SANITIZER_HOOKS=1)
endif()

# Test doubles of hal devices: a hand-moved Clock (fake_clock.hpp), a scripted CAN bus and camera (fake_devices.hpp).
add_library(cairn_test_fakes INTERFACE)
target_include_directories(cairn_test_fakes INTERFACE include)
target_link_libraries(cairn_test_fakes INTERFACE cairn_hal)
