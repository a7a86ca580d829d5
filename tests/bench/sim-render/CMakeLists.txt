# cairn-bench-sim-render: frames/s of cairn-sim rover's renderer and the projected time of a 2-minute recording.
cairn_add_bench(sim-render SOURCES sim_render.cpp DEPS cairn_sim_rover)
