// `bailando export`: world joint positions (.npy) -> animation files (.bvh, .glb) on a rest
// skeleton: the model's (--model, what the service streams) or the clip's own median bone
// lengths (docs/motion.md).
#include <iostream>

#include "absl/strings/str_format.h"
#include "core/common/constants.h"
#include "core/common/npy.h"
#include "core/common/status_macros.h"
#include "core/generation/dance_model.h"
#include "core/motion/dance_file.h"
#include "core/motion/kinematics.h"
#include "tools/bailando/command.h"
#include "tools/bailando/options.h"

namespace bailando::cli {
namespace {

class ExportCommand : public Command {
 public:
  void AddOptions(CLI::App& app) override {
    app.add_option("--joints", joints_path_,
                   ".npy of world joint positions, (T, 24, 3) or (T, 72) float32/float64, metres, "
                   "60 fps (what `generate` and the client write)")
        ->required();
    app.add_option("--out", outs_, "output file(s): .bvh or .glb, by extension (repeatable)")
        ->required();
    app.add_option("--fk-out", fk_path_,
                   "also write the joints the files' rotations give back (forward kinematics), "
                   "(T, 24, 3) .npy, as the files place them (lifted to the floor, "
                   "docs/motion.md)");
    app.add_option("--model", model_dir_,
                   "take the rest skeleton from this model folder (the one the service streams "
                   "rotations on); default: the clip's own median bone lengths");
    cleanup_.AddTo(app);
  }

  absl::Status Run() override {
    std::vector<motion::DanceFileFormat> formats;
    for (const std::string& path : outs_) {
      ASSIGN_OR_RETURN(const motion::DanceFileFormat format, motion::DanceFileFormatFromPath(path));
      formats.push_back(format);
    }
    ASSIGN_OR_RETURN(const FloatRows joints,
                     ReadFloatRows(joints_path_, {kNumJoints, 3}, /*min_rows=*/1));
    motion::RestSkeleton skeleton;
    if (!model_dir_.empty()) {
      ASSIGN_OR_RETURN(std::shared_ptr<DanceModel> model, DanceModel::Load(model_dir_));
      skeleton = model->info().rest_skeleton;
    } else {
      ASSIGN_OR_RETURN(skeleton, motion::EstimateRestSkeleton(joints.values, joints.rows));
    }
    absl::StatusOr<motion::DanceAnimation> animated =
        motion::AnimateJoints(skeleton, cleanup_.Value(), joints.values, joints.rows, kDanceFps,
                              /*foot_contacts=*/true);  // for ReportCleanup
    if (!animated.ok()) {
      return absl::Status(animated.status().code(),
                          absl::StrCat(joints_path_, ": ", animated.status().message()));
    }
    const motion::CleanedMotion* cleaned = &animated->cleaned;
    const motion::MotionFrames* animation = &animated->rotations();
    // The files' rotations against the joints they stand for: the cleaned ones (the input's with
    // --cleanup none).
    const motion::PositionError& error = animated->fk_error;
    if (!cleanup_.contacts_path.empty()) {
      RETURN_IF_ERROR(
          WriteFootContacts(cleanup_.contacts_path, cleaned->foot_contacts, joints.rows));
    }
    if (!fk_path_.empty()) {
      const std::vector<float> placed =
          motion::ForwardKinematics(skeleton, motion::LiftedToFloor(skeleton, *animation));
      RETURN_IF_ERROR(WriteNpy(fk_path_, MakeNpy(placed, {joints.rows, kNumJoints, 3})));
    }
    for (size_t i = 0; i < outs_.size(); ++i) {
      RETURN_IF_ERROR(motion::WriteDanceFile(outs_[i], skeleton, *animation, kDanceFps));
      std::cout << absl::StrFormat("wrote %s (%s, %d frames at %.0f fps)\n", outs_[i],
                                   motion::DanceFileFormatName(formats[i]), animation->num_frames,
                                   kDanceFps);
    }
    std::cerr << absl::StrFormat(
        "export: forward kinematics of the rotations vs the joints (cleanup %s): mean %.2f mm, "
        "p99 %.2f mm, max %.2f mm\n",
        cleanup_.name, error.mean_mm, error.p99_mm, error.max_mm);
    ReportCleanup(cleanup_.Value(), joints.values, *cleaned);
    return absl::OkStatus();
  }

 private:
  std::string joints_path_, model_dir_, fk_path_;
  std::vector<std::string> outs_;
  CleanupOptions cleanup_;
};

BAILANDO_REGISTER_COMMAND(ExportCommand, "export",
                          "joints (.npy) -> BVH / glTF animation on the SMPL skeleton");

}  // namespace
}  // namespace bailando::cli
