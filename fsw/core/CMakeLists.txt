cairn_add_library(cairn_core FSW SOURCES src/core.cpp DEPS Eigen3::Eigen)

# The heap-call counter (heap_calls.hpp) behind cairn-fsw's heap counter and the tests' allocation guard: an OBJECT
# library, because its malloc/new definitions must be part of the executable itself. CMake does not pass an object
# library's objects on through another target, so its users add $<TARGET_OBJECTS:cairn_heap_calls> to their
# INTERFACE link libraries.
add_library(cairn_heap_calls OBJECT src/heap_calls.cpp)
target_include_directories(cairn_heap_calls PUBLIC include)
target_link_libraries(cairn_heap_calls PUBLIC cairn_fsw_flags)
if(CAIRN_SANITIZE)
  # ASan owns malloc and new: count through its allocator hooks instead of defining them.
  target_compile_definitions(cairn_heap_calls PRIVATE CAIRN_HEAP_CALLS_SANITIZER_HOOKS=1)
endif()
