// Software rasteriser for the stick figure: anti-aliased capsules (distance to a segment) blended
// into an RGB image.
#include "core/render/preview_renderer.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/common/smpl_skeleton.h"

namespace bailando::render {
namespace {

constexpr Rgb kBackground = {28, 28, 34};
constexpr Rgb kFloorLine = {62, 62, 72};
constexpr Rgb kLeftColour = {80, 160, 255};
constexpr Rgb kRightColour = {255, 130, 70};
constexpr Rgb kMidColour = {235, 235, 235};

struct Capsule {
  double x0, y0, x1, y1;  // pixels
  double radius;          // pixels
  double depth;
  Rgb colour;
};

// Blends an anti-aliased capsule (a thick segment with round ends) into the image.
void DrawCapsule(RgbImage& image, const Capsule& c) {
  const int x_lo = std::max(0, static_cast<int>(std::floor(std::min(c.x0, c.x1) - c.radius - 1)));
  const int x_hi =
      std::min(image.width - 1, static_cast<int>(std::ceil(std::max(c.x0, c.x1) + c.radius + 1)));
  const int y_lo = std::max(0, static_cast<int>(std::floor(std::min(c.y0, c.y1) - c.radius - 1)));
  const int y_hi =
      std::min(image.height - 1, static_cast<int>(std::ceil(std::max(c.y0, c.y1) + c.radius + 1)));
  const double dx = c.x1 - c.x0, dy = c.y1 - c.y0;
  const double length_sq = dx * dx + dy * dy;
  for (int y = y_lo; y <= y_hi; ++y) {
    for (int x = x_lo; x <= x_hi; ++x) {
      const double px = x + 0.5 - c.x0, py = y + 0.5 - c.y0;
      const double t = length_sq > 0 ? std::clamp((px * dx + py * dy) / length_sq, 0.0, 1.0) : 0.0;
      const double ex = px - t * dx, ey = py - t * dy;
      const double coverage = std::clamp(c.radius + 0.5 - std::sqrt(ex * ex + ey * ey), 0.0, 1.0);
      if (coverage <= 0) continue;
      uint8_t* p = image.at(x, y);
      p[0] = static_cast<uint8_t>(std::lround(p[0] + (c.colour.r - p[0]) * coverage));
      p[1] = static_cast<uint8_t>(std::lround(p[1] + (c.colour.g - p[1]) * coverage));
      p[2] = static_cast<uint8_t>(std::lround(p[2] + (c.colour.b - p[2]) * coverage));
    }
  }
}

Rgb SideColour(int joint) {
  const int side = JointSide(joint);
  return side > 0 ? kLeftColour : (side < 0 ? kRightColour : kMidColour);
}

}  // namespace

absl::Status ValidatePreviewOptions(const PreviewOptions& o) {
  if (o.width < 16 || o.height < 16 || o.width > 4096 || o.height > 4096 || o.width % 2 ||
      o.height % 2) {
    return absl::InvalidArgumentError(
        absl::StrCat("preview size ", o.width, "x", o.height, " must be even and within 16..4096"));
  }
  if (!(o.view_height_metres > 0.1) || std::abs(o.view_pitch_degrees) > 80) {
    return absl::InvalidArgumentError(
        "preview view height must exceed 0.1 m and the pitch lie within +-80 degrees");
  }
  return absl::OkStatus();
}

PreviewRenderer::PreviewRenderer(std::vector<float> joints, int num_frames,
                                 const PreviewOptions& options)
    : joints_(std::move(joints)), num_frames_(num_frames), options_(options) {
  // Centre on the root's mean floor position over the clip.
  double sx = 0, sz = 0;
  for (int f = 0; f < num_frames_; ++f) {
    sx += joints_[static_cast<size_t>(f) * kNumJoints * 3];
    sz += joints_[static_cast<size_t>(f) * kNumJoints * 3 + 2];
  }
  centre_x_ = num_frames_ ? sx / num_frames_ : 0;
  centre_z_ = num_frames_ ? sz / num_frames_ : 0;
  // The floor: the median over frames of the lowest joint's height. Corpus dances stand on y = 0,
  // generated ones start with the root at the origin (as the original integrates it), feet ~0.9 m
  // below; a slowly drifting root then shows as the dancer sinking or rising.
  std::vector<float> lowest(static_cast<size_t>(num_frames_));
  for (int f = 0; f < num_frames_; ++f) {
    float low = joints_[static_cast<size_t>(f) * kNumJoints * 3 + 1];
    for (int k = 1; k < kNumJoints; ++k)
      low = std::min(low, joints_[(static_cast<size_t>(f) * kNumJoints + k) * 3 + 1]);
    lowest[static_cast<size_t>(f)] = low;
  }
  if (!lowest.empty()) {
    std::nth_element(lowest.begin(), lowest.begin() + lowest.size() / 2, lowest.end());
    floor_y_ = lowest[lowest.size() / 2];
  }
  pixels_per_metre_ = options_.height / options_.view_height_metres;
}

absl::StatusOr<PreviewRenderer> PreviewRenderer::Create(absl::Span<const float> joints,
                                                        int num_frames,
                                                        const PreviewOptions& options) {
  if (absl::Status s = ValidatePreviewOptions(options); !s.ok()) return s;
  if (num_frames < 1 || joints.size() != static_cast<size_t>(num_frames) * kNumJoints * 3) {
    return absl::InvalidArgumentError(
        absl::StrCat("joints hold ", joints.size(), " values, expected ", num_frames, " x 24 x 3"));
  }
  for (float v : joints) {
    if (!std::isfinite(v)) return absl::InvalidArgumentError("joints contain NaN or infinity");
  }
  return PreviewRenderer(std::vector<float>(joints.begin(), joints.end()), num_frames, options);
}

void PreviewRenderer::Project(double x, double y, double z, double* px, double* py,
                              double* depth) const {
  const double yaw = DegToRad(options_.view_yaw_degrees),
               pitch = DegToRad(options_.view_pitch_degrees);
  // Camera in front of the dancer (on +z), turned by yaw about y, then raised by pitch.
  const double cx = x - centre_x_, cz = z - centre_z_;
  const double rx = std::cos(yaw) * cx - std::sin(yaw) * cz;
  const double rz = std::sin(yaw) * cx + std::cos(yaw) * cz;
  // Looking down by `pitch`: far floor points (negative rz) rise towards the horizon.
  const double h = y - floor_y_;
  const double up = std::cos(pitch) * h - std::sin(pitch) * rz;
  *depth = std::cos(pitch) * rz + std::sin(pitch) * h;
  // The floor sits 8 % above the bottom edge; the figure's left (+x) appears on the image's right,
  // as when facing a dancer.
  *px = options_.width / 2.0 + rx * pixels_per_metre_;
  *py = options_.height * 0.92 - up * pixels_per_metre_;
}

RgbImage PreviewRenderer::Render(int frame) const {
  RgbImage image(options_.width, options_.height, kBackground);
  frame = std::clamp(frame, 0, num_frames_ - 1);
  const float* j = &joints_[static_cast<size_t>(frame) * kNumJoints * 3];
  const double line = std::max(1.0, options_.height / 400.0);

  // Floor grid: 0.5 m squares over 3 m x 3 m around the centre.
  std::vector<Capsule> floor;
  for (int i = -3; i <= 3; ++i) {
    const double offset = 0.5 * i;
    double ax, ay, bx, by, d;
    Project(centre_x_ + offset, floor_y_, centre_z_ - 1.5, &ax, &ay, &d);
    Project(centre_x_ + offset, floor_y_, centre_z_ + 1.5, &bx, &by, &d);
    floor.push_back({ax, ay, bx, by, 0.5 * line, 0, kFloorLine});
    Project(centre_x_ - 1.5, floor_y_, centre_z_ + offset, &ax, &ay, &d);
    Project(centre_x_ + 1.5, floor_y_, centre_z_ + offset, &bx, &by, &d);
    floor.push_back({ax, ay, bx, by, 0.5 * line, 0, kFloorLine});
  }
  for (const Capsule& c : floor) DrawCapsule(image, c);

  // Shadow: a flat dark disc under the pelvis.
  double sx, sy, sd;
  Project(j[0], floor_y_, j[2], &sx, &sy, &sd);
  DrawCapsule(image, {sx - 0.18 * pixels_per_metre_,
                      sy,
                      sx + 0.18 * pixels_per_metre_,
                      sy,
                      3 * line,
                      0,
                      {18, 18, 22}});

  std::vector<Capsule> parts;
  double px[kNumJoints], py[kNumJoints], depth[kNumJoints];
  for (int k = 0; k < kNumJoints; ++k)
    Project(j[3 * k], j[3 * k + 1], j[3 * k + 2], &px[k], &py[k], &depth[k]);
  for (const auto& [parent, child] : SmplBones()) {
    parts.push_back({px[parent], py[parent], px[child], py[child], 2.5 * line,
                     0.5 * (depth[parent] + depth[child]), SideColour(child)});
  }
  for (int k = 0; k < kNumJoints; ++k) {
    parts.push_back({px[k], py[k], px[k], py[k], 3.5 * line, depth[k] + 1e-3, SideColour(k)});
  }
  // The head: a disc 0.1 m in radius above the head joint.
  double hx, hy, hd;
  Project(j[3 * kHead], j[3 * kHead + 1] + 0.08, j[3 * kHead + 2], &hx, &hy, &hd);
  parts.push_back({hx, hy, hx, hy, 0.1 * pixels_per_metre_, hd, kMidColour});
  std::stable_sort(parts.begin(), parts.end(),
                   [](const Capsule& a, const Capsule& b) { return a.depth < b.depth; });
  for (const Capsule& c : parts) DrawCapsule(image, c);
  return image;
}

}  // namespace bailando::render
