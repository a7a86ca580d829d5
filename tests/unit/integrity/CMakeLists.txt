cairn_add_test(cairn_integrity_tests SOURCES test_integrity.cpp DEPS cairn_integrity cairn_slam
  ALLOC_GUARD)
