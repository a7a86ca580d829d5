# FastSLAM 2.0 and the RBPF of seed 004 (fsw/particle, PF-01..13).
cairn_add_test(cairn_particle_tests SOURCES test_particle_weights.cpp test_planar_pose.cpp test_fastslam2.cpp
  test_fastslam2_convergence.cpp test_rbpf.cpp DEPS cairn_particle)
cairn_add_test(cairn_particle_zero_heap SOURCES test_fastslam2_zero_heap.cpp DEPS cairn_particle ALLOC_GUARD
  LABELS unit heavy)
