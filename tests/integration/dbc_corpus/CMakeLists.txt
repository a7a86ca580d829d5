# The real DBC corpus (shared/data/dbc-corpus) read by cairn and by canmatrix (run by /usr/bin/python3), parse and
# decoding compared; the decoding goes through cairn-can as a user runs it. ~10-20 s.
find_package(nlohmann_json 3 QUIET)
if(TARGET cairn-can AND nlohmann_json_FOUND AND NOT CMAKE_CROSSCOMPILING)
  cairn_add_test(test_dbc_corpus SOURCES test_dbc_corpus.cpp
    DEPS cairn_odometry nlohmann_json::nlohmann_json LABELS integration heavy)
  target_compile_definitions(test_dbc_corpus PRIVATE CAIRN_CAN_TOOL="$<TARGET_FILE:cairn-can>")
  add_dependencies(test_dbc_corpus cairn-can)
else()
  message(STATUS "test_dbc_corpus: needs cairn-can, nlohmann-json and a host build")
endif()
