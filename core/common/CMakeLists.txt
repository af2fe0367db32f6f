# bailando_common: small utilities every layer uses (no LibTorch, no gRPC).
add_library(bailando_common
  npy.cc
)
bailando_target_defaults(bailando_common)
target_link_libraries(bailando_common PUBLIC absl::status absl::statusor absl::strings absl::span)
