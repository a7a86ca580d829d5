# The flight code's stack depth against the stack the real-time setup pre-faults (config/rover.yaml
# realtime.prefault_stack_kib): the deepest known frames (rigid-body fusion at the largest body) and RoverSlam's
# whole frame pipeline on the synthetic Mars yard, run on a painted stack whose high-water mark is measured.
cairn_add_test(stack_budget_test SOURCES stack_budget_test.cpp DEPS cairn_slam cairn_fsw_config)
target_include_directories(stack_budget_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/unit/rover_slam)
target_compile_definitions(stack_budget_test PRIVATE CAIRN_STACK_SANITIZED=$<BOOL:${CAIRN_SANITIZE}>)
