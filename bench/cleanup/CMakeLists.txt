# The cost per frame of each motion cleanup option (docs/motion.md, "Cleanup"): a dance's joints
# through motion::MotionCleaner in stream-sized chunks.
add_executable(cleanup_bench cleanup_bench.cc)
bailando_target_defaults(cleanup_bench)
target_link_libraries(cleanup_bench PRIVATE bailando_motion bailando_generation CLI11::CLI11
                      absl::str_format)
