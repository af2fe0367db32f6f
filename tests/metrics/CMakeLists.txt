# tests/metrics/: the dance metrics against the original Bailando evaluation code (reference data
# in tests/data/metrics), their unit tests, and `bailando evaluate-motion` run as a script.
bailando_add_test(NAME metrics_test
  SOURCES motion_features_test.cc feature_distance_test.cc collapse_metrics_test.cc
          motion_beats_test.cc beat_align_score_test.cc motion_evaluation_test.cc
          evaluate_motion_cli_test.cc plausibility_test.cc
  LIBS bailando_metrics bailando_motion nlohmann_json::nlohmann_json)
add_dependencies(metrics_test bailando)
