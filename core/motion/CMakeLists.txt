# bailando_motion: dances as skeleton animation. The rest skeleton, inverse and forward kinematics
# (positions <-> local rotations), and the BVH and glTF writers. No LibTorch; Eigen for the
# rotations, tinygltf for .glb.
find_package(Eigen3 3.3 CONFIG REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED)
add_library(bailando_motion
  bvh_writer.cc
  continuity.cc
  dance_file.cc
  foot_contacts.cc
  gltf_writer.cc
  kinematics.cc
  motion_cleanup.cc
  rest_skeleton.cc
)
add_library(bailando::motion ALIAS bailando_motion)
bailando_target_defaults(bailando_motion)
target_link_libraries(bailando_motion
  PUBLIC bailando_common absl::status absl::statusor absl::span
  PRIVATE Eigen3::Eigen TinyGLTF::TinyGLTF absl::strings absl::str_format)
