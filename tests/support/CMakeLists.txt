# Test support: shared-data lookup, running a tool (run_command.hpp), the allocation guard and fakes used across
# the test suites.
add_library(cairn_test_support STATIC src/shared_data.cpp src/run_command.cpp)
target_include_directories(cairn_test_support PUBLIC include)
target_link_libraries(cairn_test_support PUBLIC cairn_flags cairn_source_dir GTest::gtest)

# The allocation guard: the tests' view of fsw/core's heap-call counter (cairn_heap_calls), which replaces malloc &
# co. for the whole test process. Both are OBJECT libraries, whose definitions must be linked into the executable
# itself, never left behind in an archive; the guard hands the counter's object file on to whoever links it.
add_library(cairn_alloc_guard OBJECT src/alloc_guard.cpp)
target_include_directories(cairn_alloc_guard PUBLIC include)
target_link_libraries(cairn_alloc_guard PUBLIC cairn_flags cairn_heap_calls GTest::gtest
                      INTERFACE $<TARGET_OBJECTS:cairn_heap_calls>)

# Test doubles of hal devices: a hand-moved Clock (fake_clock.hpp), a scripted CAN bus and camera (fake_devices.hpp).
add_library(cairn_test_fakes INTERFACE)
target_include_directories(cairn_test_fakes INTERFACE include)
target_link_libraries(cairn_test_fakes INTERFACE cairn_hal)
