# Unit tests of fsw/estimation and of the point-quaternion algebra in fsw/core (one file per feature).
cairn_add_test(cairn_test_point_quaternion SOURCES test_point_quaternion.cpp DEPS cairn_core)
cairn_add_test(cairn_test_ekf_state SOURCES test_ekf_state.cpp DEPS cairn_estimation)
cairn_add_test(cairn_test_motion_model SOURCES test_motion_model.cpp DEPS cairn_estimation)
cairn_add_test(cairn_test_point_measurement SOURCES test_point_measurement.cpp DEPS cairn_estimation)
cairn_add_test(cairn_test_ekf_update SOURCES test_ekf_update.cpp DEPS cairn_estimation)
cairn_add_test(cairn_test_update_bit_identity SOURCES test_update_bit_identity.cpp DEPS cairn_estimation)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_estimator_lifecycle.cpp)
  cairn_add_test(cairn_test_estimator_lifecycle SOURCES test_estimator_lifecycle.cpp DEPS cairn_estimation)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_estimator_zero_heap.cpp)
  cairn_add_test(cairn_test_estimator_zero_heap SOURCES test_estimator_zero_heap.cpp DEPS cairn_estimation ALLOC_GUARD
                 LABELS unit heavy)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_estimator_consistency.cpp)
  cairn_add_test(cairn_test_estimator_consistency SOURCES test_estimator_consistency.cpp DEPS cairn_estimation
                 LABELS unit heavy)
endif()

# Rigid-body tests (RB's): test_rb_*.cpp, and test_rb_opencv_*.cpp for those that use the OpenCV oracle.
file(GLOB CAIRN_RB_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_rb_*.cpp)
foreach(src IN LISTS CAIRN_RB_TESTS)
  get_filename_component(stem ${src} NAME_WE)
  if(stem MATCHES "^test_rb_opencv_")
    cairn_add_test(cairn_${stem} SOURCES ${src} DEPS cairn_estimation OPENCV)
  else()
    cairn_add_test(cairn_${stem} SOURCES ${src} DEPS cairn_estimation)
  endif()
endforeach()
