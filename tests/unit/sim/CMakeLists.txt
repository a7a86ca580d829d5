cairn_add_test(cairn_sim_tests SOURCES test_paper_paths.cpp test_paper_scene.cpp DEPS cairn_sim)
# The Mars-yard rover recording generator (cairn-sim rover).
cairn_add_test(cairn_sim_rover_tests SOURCES test_rover_route.cpp test_rover_can.cpp test_rover_render.cpp
  test_rover_variants.cpp
  DEPS cairn_sim_rover cairn_vision cairn_odometry cairn_candump)
# Renders and runs the feature extractor on a dozen full-size frames: ~10 s.
cairn_add_test(cairn_sim_rover_feature_tests SOURCES test_rover_features.cpp DEPS cairn_sim_rover cairn_vision
  LABELS unit heavy)
if(CAIRN_HAVE_YAML)
  cairn_add_test(cairn_sim_rover_config_tests SOURCES test_rover_config.cpp DEPS cairn_sim_rover yaml-cpp)
endif()
# The paper study's CI regression: 24 full 2,800-frame runs (about 1-2 minutes on one core).
cairn_add_test(cairn_sim_paper_regression_tests SOURCES test_paper_regression.cpp DEPS cairn_sim LABELS unit heavy)
