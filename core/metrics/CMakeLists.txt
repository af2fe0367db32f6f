# bailando_metrics: the paper's dance metrics (docs/metrics.md): the AIST++ kinetic and geometric
# motion features, FID and diversity as Bailando's utils/metrics_new.py computes them, the Beat
# Align Score with its motion beats, the collapse measures, the plausibility measures (foot
# skating, PFC, penetration, bone stretch, rotation turns: the last on bailando_motion's inverse
# kinematics), and the folder evaluation behind `bailando evaluate-motion`.
# No LibTorch; Eigen (MatrixFunctions) for the matrix square root.
find_package(Eigen3 3.3 CONFIG REQUIRED)
add_library(bailando_metrics
  beat_align_score.cc
  collapse_metrics.cc
  feature_distance.cc
  motion_beats.cc
  motion_evaluation.cc
  motion_features.cc
  plausibility.cc
)
add_library(bailando::metrics ALIAS bailando_metrics)
bailando_target_defaults(bailando_metrics)
target_link_libraries(bailando_metrics
  PUBLIC bailando_common bailando_motion absl::status absl::statusor absl::span
  PRIVATE Eigen3::Eigen absl::strings nlohmann_json::nlohmann_json)
