# bench/motion: rotation pops of the inverse kinematics on generated dances (docs/motion.md).
add_executable(ik_continuity ik_continuity.cc)
bailando_target_defaults(ik_continuity)
target_link_libraries(ik_continuity PRIVATE bailando_generation bailando_motion bailando_audio
                      bailando_corpus CLI11::CLI11 absl::strings absl::str_format)
