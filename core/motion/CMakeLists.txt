# bailando_motion: dances as skeleton animation. The rest skeleton and bone lengths, inverse and
# forward kinematics (positions <-> local rotations; forward_kinematics.h is the project's one FK,
# the corpus's too), and the BVH and glTF writers. No LibTorch; Eigen (public: the headers hold
# Eigen vectors) for the geometry, tinygltf for .glb.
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
  PUBLIC bailando_common Eigen3::Eigen absl::status absl::statusor absl::span
  PRIVATE TinyGLTF::TinyGLTF absl::strings absl::str_format)
