# Every requirement in a component README names a test that exists, carries an id of the one format (PREFIX-NN)
# used once, docs/verification-matrix.md is current, and no document cites an issue number
# (tools/docs/verification_matrix.py; without options it regenerates the matrix).
find_program(CAIRN_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(CAIRN_PYTHON3)
  set(_cairn_matrix ${PROJECT_SOURCE_DIR}/tools/docs/verification_matrix.py)
  add_test(NAME docs.VerificationMatrix COMMAND ${CAIRN_PYTHON3} ${_cairn_matrix} --check)
  add_test(NAME docs.RequirementIds COMMAND ${CAIRN_PYTHON3} ${_cairn_matrix} --check-ids)
  add_test(NAME docs.NoIssueCitations COMMAND ${CAIRN_PYTHON3} ${_cairn_matrix} --check-citations)
  set_tests_properties(docs.VerificationMatrix docs.RequirementIds docs.NoIssueCitations PROPERTIES LABELS "integration")
endif()
