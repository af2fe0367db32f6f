// Draws SMPL joint sequences as a stick figure: orthographic camera at a slight 3/4 view from a
// little above, a floor grid, bones from the SMPL tree coloured by side (left blue, right orange),
// nearest bones drawn last. The framing is fixed for the whole clip so the floor never jumps.
#pragma once

#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/render/rgb_image.h"

namespace bailando::render {

struct PreviewOptions {
  int width = 480;  // pixels; even, as H.264 in yuv420p needs
  int height = 480;
  double view_yaw_degrees = 25;  // camera turned about the vertical axis (0 = straight front view)
  double view_pitch_degrees = 12;   // camera raised, looking down, so the floor reads as a plane
  double view_height_metres = 2.3;  // world height that fills the image
};
absl::Status ValidatePreviewOptions(const PreviewOptions& options);

class PreviewRenderer {
 public:
  // joints: (num_frames, 24, 3) world metres, y up (the corpus's and the service's layout).
  static absl::StatusOr<PreviewRenderer> Create(absl::Span<const float> joints, int num_frames,
                                                const PreviewOptions& options);

  int num_frames() const { return num_frames_; }
  RgbImage Render(int frame) const;

 private:
  PreviewRenderer(std::vector<float> joints, int num_frames, const PreviewOptions& options);
  // World point -> image x, y (pixels) and depth (larger = nearer the camera).
  void Project(double x, double y, double z, double* px, double* py, double* depth) const;

  std::vector<float> joints_;
  int num_frames_;
  PreviewOptions options_;
  double centre_x_ = 0, centre_z_ = 0;  // world point at the image's horizontal centre, metres
  double floor_y_ = 0;  // metres: the height drawn as the floor (see the constructor)
  double pixels_per_metre_ = 1;
};

}  // namespace bailando::render
