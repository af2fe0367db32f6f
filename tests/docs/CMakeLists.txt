# tests/docs/: every ```sh example of README.md and docs/*.md, checked against the programs' --help
# and, unless annotated otherwise, run in a scratch folder (doc_examples.py says how). Fixed ports
# (50051, 8080, 9090, as the docs write them): RUN_SERIAL. ctest cannot build targets: this needs
# the whole build (scripts/build.sh).
add_test(NAME docs_examples_test
  COMMAND ${BAILANDO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/doc_examples.py
    --source ${PROJECT_SOURCE_DIR} --build ${PROJECT_BINARY_DIR}
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(docs_examples_test PROPERTIES LABELS slow TIMEOUT 900 RUN_SERIAL TRUE)
