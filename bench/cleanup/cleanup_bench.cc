// The cost per frame of each motion cleanup option (docs/motion.md, "Cleanup"): the joints of a
// dance (.npy, (T, 24, 3), what `bailando generate` writes) through motion::MotionCleaner on the
// model's rest skeleton, in chunks of --chunk frames as a stream converts them, with the
// rotations and the foot contacts also produced (what a stream with every output asks for) and
// without (joints only). Prints microseconds per frame, the best of --repeats runs.
//
//   cleanup_bench --model models/demo --joints dance.npy [--chunk 64] [--repeats 5]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/strings/str_format.h"
#include "core/common/constants.h"
#include "core/common/npy.h"
#include "core/generation/dance_model.h"
#include "core/motion/motion_cleanup.h"

namespace bailando {
namespace {

// Seconds for one pass over the clip, the best of `repeats`.
double BestPass(const motion::RestSkeleton& skeleton, motion::MotionCleanup cleanup,
                motion::MotionCleaner::Outputs outputs, const FloatRows& joints, int64_t chunk,
                int repeats) {
  double best = 1e30;
  for (int r = 0; r < repeats; ++r) {
    motion::MotionCleaner cleaner(skeleton, cleanup, outputs, kDanceFps);
    const auto start = std::chrono::steady_clock::now();
    for (int64_t f = 0; f < joints.rows; f += chunk) {
      const int64_t n = std::min(chunk, joints.rows - f);
      const absl::StatusOr<motion::CleanedMotion> cleaned = cleaner.Convert(
          absl::MakeConstSpan(joints.values).subspan(f * kPoseChannels, n * kPoseChannels), n);
      if (!cleaned.ok()) {
        std::fprintf(stderr, "%s\n", std::string(cleaned.status().message()).c_str());
        std::exit(1);
      }
    }
    best = std::min(
        best, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  return best;
}

int Main(int argc, char** argv) {
  CLI::App app("the cost per frame of each motion cleanup option");
  std::string model_dir, joints_path;
  int64_t chunk = 64;
  int repeats = 5;
  app.add_option("--model", model_dir, "model folder (its rest skeleton)")->required();
  app.add_option("--joints", joints_path, "(T, 24, 3) joints .npy")->required();
  app.add_option("--chunk", chunk, "frames per Convert call")->check(CLI::PositiveNumber);
  app.add_option("--repeats", repeats, "passes (the best is printed)")->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  const absl::StatusOr<std::shared_ptr<DanceModel>> model = DanceModel::Load(model_dir);
  const absl::StatusOr<FloatRows> joints = ReadFloatRows(joints_path, {kNumJoints, 3}, 1);
  if (!model.ok() || !joints.ok()) {
    std::fprintf(stderr, "%s\n",
                 std::string((model.ok() ? joints.status() : model.status()).message()).c_str());
    return 1;
  }
  const motion::RestSkeleton& skeleton = (*model)->info().rest_skeleton;
  std::printf("%lld frames, chunks of %lld, best of %d\n", static_cast<long long>(joints->rows),
              static_cast<long long>(chunk), repeats);
  std::printf("%-10s %22s %26s\n", "cleanup", "joints only (us/frame)",
              "+ rotations, contacts (us/frame)");
  for (motion::MotionCleanup cleanup : {motion::MotionCleanup::kNone, motion::MotionCleanup::kRigid,
                                        motion::MotionCleanup::kFootLock}) {
    motion::MotionCleaner::Outputs all;
    all.rotations = true;
    all.foot_contacts = true;
    const double bare = BestPass(skeleton, cleanup, {}, *joints, chunk, repeats);
    const double full = BestPass(skeleton, cleanup, all, *joints, chunk, repeats);
    std::printf("%-10s %22.2f %26.2f\n", motion::MotionCleanupName(cleanup),
                1e6 * bare / joints->rows, 1e6 * full / joints->rows);
  }
  return 0;
}

}  // namespace
}  // namespace bailando

int main(int argc, char** argv) { return bailando::Main(argc, argv); }
