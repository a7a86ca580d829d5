# The end-to-end test with ground truth: simulator -> cairn-fsw -> UDP -> cairn-ground -> cairn-eval.
# Host only: it starts processes, which qemu-user cannot do here, and the ground tools are not cross-built.
if(CMAKE_CROSSCOMPILING OR NOT TARGET cairn-fsw OR NOT TARGET cairn-sim OR NOT TARGET cairn-ground
   OR NOT TARGET cairn-eval)
  message(STATUS "tests/integration/e2e: needs cairn-sim, cairn-fsw, cairn-ground and cairn-eval (host build)")
  return()
endif()
add_test(NAME MarsYardEndToEnd.ShortDriveThroughTheFlightSoftwareBeatsDeadReckoningDeterministically
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mars_yard_e2e_test.sh $<TARGET_FILE_DIR:cairn-fsw>)
# One label, joined with "-" like cairn_add_test does: the aarch64 suite leaves heavy tests out with -LE heavy.
set_tests_properties(MarsYardEndToEnd.ShortDriveThroughTheFlightSoftwareBeatsDeadReckoningDeterministically
                     PROPERTIES LABELS "integration-heavy" TIMEOUT 600)
