# tests/motion/: the rest skeleton, inverse / forward kinematics and the dance file writers.
find_package(Eigen3 3.3 CONFIG REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED)
bailando_add_test(NAME motion_test SOURCES kinematics_test.cc dance_file_test.cc
  LIBS bailando_motion Eigen3::Eigen TinyGLTF::TinyGLTF)
