# tests/motion/: the rest skeleton, inverse / forward kinematics and the dance file writers.
find_package(Eigen3 3.3 CONFIG REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED)
bailando_add_test(NAME motion_test SOURCES kinematics_test.cc dance_file_test.cc
  motion_cleanup_test.cc
  LIBS bailando_motion Eigen3::Eigen TinyGLTF::TinyGLTF)
bailando_add_test(NAME motion_generated_dance_test SOURCES generated_dance_test.cc
  LIBS bailando_motion bailando_generation bailando_audio bailando_corpus)

# Interop (tests/motion/interop, docs/motion-interop.md): the exported files as other tools read
# them. Each exports a demo-model dance with the bailando binary; building that binary first is up
# to the caller (ctest cannot depend on a target). node + the root package.json's node_modules
# (npm ci) for the validator, Debian's blender for the import test; missing ones fail.
add_test(NAME motion_gltf_validator_test
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/interop/gltf_validator_test.sh $<TARGET_FILE:bailando>
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(motion_gltf_validator_test PROPERTIES LABELS quick TIMEOUT 300)
add_test(NAME motion_blender_test
  COMMAND ${BAILANDO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/interop/blender_test.py
    --bailando $<TARGET_FILE:bailando>
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(motion_blender_test PROPERTIES LABELS quick TIMEOUT 600)
