# cairn-sim: the ground-side simulators (the paper's measurement-level study, the Mars-yard rover).
cairn_add_library(cairn_sim SOURCES src/paper_paths.cpp src/spline.cpp src/paper_scene.cpp src/paper_study.cpp
  DEPS Eigen3::Eigen cairn_core cairn_estimation cairn_eval)
# The rover recording generator: reuses the recording writer of tools/convert, the DBC encoder and frame sealer
# of fsw/odometry, candump formatting and the lens models of fsw/vision (one lens definition for rendering and
# estimation). Route files are YAML (yaml-cpp); without it only the built-in routes exist.
cairn_add_library(cairn_sim_rover SOURCES src/rover_route.cpp src/rover_scene.cpp src/rover_recording.cpp
  DEPS Eigen3::Eigen cairn_vision cairn_odometry cairn_candump cairn_recording_writer Threads::Threads)
if(CAIRN_HAVE_YAML)
  target_link_libraries(cairn_sim_rover PUBLIC yaml-cpp)
  target_compile_definitions(cairn_sim_rover PRIVATE CAIRN_SIM_HAVE_YAML=1)
endif()
add_executable(cairn-sim src/main.cpp)
target_link_libraries(cairn-sim PRIVATE cairn_sim cairn_sim_rover)
