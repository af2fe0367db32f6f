// The BVH and glTF writers: structure, names, what a reader gets back, the format choice by
// extension and no partial file on failure.
#include "core/motion/dance_file.h"

#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <cstring>
#include <sstream>

#include "absl/strings/str_split.h"
#include "core/common/file_io.h"
#include "core/common/smpl_skeleton.h"
#include "core/motion/bvh_writer.h"
#include "core/motion/gltf_writer.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"

namespace bailando::motion {
namespace {

using ::bailando::testing::PathExists;
using ::bailando::testing::StatusIs;
using ::bailando::testing::TempDir;
using ::testing::HasSubstr;

RestSkeleton Skeleton() {
  std::array<double, kNumJoints> lengths{};
  for (int j = 1; j < kNumJoints; ++j) lengths[j] = 0.1 + 0.01 * j;
  return MakeRestSkeleton(lengths);
}

// A few frames of smoothly turning joints.
MotionFrames Motion(int frames) {
  MotionFrames motion;
  motion.num_frames = frames;
  for (int f = 0; f < frames; ++f) {
    for (int j = 0; j < kNumJoints; ++j) {
      const Eigen::Quaterniond q(
          Eigen::AngleAxisd(0.02 * f * (j + 1), Eigen::Vector3d(1, j % 3, 0.5).normalized()));
      motion.local_rotations.insert(motion.local_rotations.end(),
                                    {static_cast<float>(q.x()), static_cast<float>(q.y()),
                                     static_cast<float>(q.z()), static_cast<float>(q.w())});
    }
    motion.root_positions.insert(motion.root_positions.end(), {0.01f * f, 0.9f, -0.02f * f});
  }
  return motion;
}

TEST(BvhWriterTest, HierarchyChannelsAndFramesFollowTheSkeleton) {
  const RestSkeleton skeleton = Skeleton();
  const MotionFrames motion = Motion(5);
  const std::string bvh = BvhText(skeleton, motion, 60);
  EXPECT_THAT(bvh, HasSubstr("ROOT pelvis\n{\n  OFFSET 0.000000 0.000000 0.000000\n  CHANNELS 6 "
                             "Xposition Yposition Zposition Zrotation Xrotation Yrotation"));
  for (int j = 1; j < kNumJoints; ++j)
    EXPECT_THAT(bvh, HasSubstr(std::string("JOINT ") + kSmplJointNames[j] + "\n"));
  EXPECT_THAT(bvh, HasSubstr("MOTION\nFrames: 5\nFrame Time: 0.01666667\n"));
  // One motion line per frame: 6 root channels + 3 for each of the 23 other joints.
  const std::vector<std::string> lines =
      absl::StrSplit(bvh.substr(bvh.find("Frame Time")), '\n', absl::SkipEmpty());
  ASSERT_EQ(lines.size(), 6u);
  EXPECT_EQ(std::vector<std::string>(absl::StrSplit(lines[1], ' ')).size(), 6u + 3 * 23);
  // Leaves end in an End Site: head, two hands, two feet.
  size_t sites = 0;
  for (size_t at = bvh.find("End Site"); at != std::string::npos; at = bvh.find("End Site", at + 1))
    ++sites;
  EXPECT_EQ(sites, 5u);
}

TEST(BvhWriterTest, EulerAnglesComposeBackToTheRotation) {
  const MotionFrames motion = Motion(40);
  for (size_t i = 0; i < motion.local_rotations.size(); i += 4) {
    const float* q = &motion.local_rotations[i];
    const std::array<double, 3> zxy = QuaternionToEulerZxy(q);
    const Eigen::Quaterniond back = Eigen::AngleAxisd(zxy[0], Eigen::Vector3d::UnitZ()) *
                                    Eigen::AngleAxisd(zxy[1], Eigen::Vector3d::UnitX()) *
                                    Eigen::AngleAxisd(zxy[2], Eigen::Vector3d::UnitY());
    const Eigen::Quaterniond original(q[3], q[0], q[1], q[2]);
    ASSERT_NEAR(std::fabs(back.dot(original.normalized())), 1.0, 1e-9) << i;
  }
}

TEST(GltfWriterTest, TinygltfReadsBackTheSkeletonSkinAndAnimation) {
  const RestSkeleton skeleton = Skeleton();
  const MotionFrames motion = Motion(30);
  ASSERT_OK_AND_ASSIGN(const std::string glb, GlbBytes(skeleton, motion, 60));
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string error, warning;
  ASSERT_TRUE(loader.LoadBinaryFromMemory(&model, &error, &warning,
                                          reinterpret_cast<const unsigned char*>(glb.data()),
                                          static_cast<unsigned int>(glb.size())))
      << error;
  ASSERT_EQ(model.nodes.size(), static_cast<size_t>(kNumJoints + 1));
  for (int j = 0; j < kNumJoints; ++j) {
    EXPECT_EQ(model.nodes[j].name, kSmplJointNames[j]);
    EXPECT_EQ(model.nodes[j].children, SmplChildren(j));
  }
  ASSERT_EQ(model.skins.size(), 1u);
  EXPECT_EQ(model.skins[0].joints.size(), static_cast<size_t>(kNumJoints));
  ASSERT_EQ(model.animations.size(), 1u);
  const tinygltf::Animation& animation = model.animations[0];
  ASSERT_EQ(animation.channels.size(), static_cast<size_t>(kNumJoints + 1));
  // The rotation keys of joint 5 are its local rotations, frame by frame, at 60 fps.
  for (const tinygltf::AnimationChannel& channel : animation.channels) {
    if (channel.target_node != 5 || channel.target_path != "rotation") continue;
    const tinygltf::AnimationSampler& sampler = animation.samplers[channel.sampler];
    const tinygltf::Accessor& input = model.accessors[sampler.input];
    const tinygltf::Accessor& output = model.accessors[sampler.output];
    ASSERT_EQ(input.count, 30u);
    EXPECT_DOUBLE_EQ(input.maxValues[0], static_cast<float>(29 / 60.0));
    const tinygltf::BufferView& view = model.bufferViews[output.bufferView];
    const float* keys = reinterpret_cast<const float*>(
        &model.buffers[view.buffer].data[view.byteOffset + output.byteOffset]);
    for (int f = 0; f < 30; ++f) {
      for (int k = 0; k < 4; ++k)
        ASSERT_EQ(keys[f * 4 + k], motion.local_rotations[(f * kNumJoints + 5) * 4 + k]);
    }
  }
}

TEST(DanceFileTest, TheExtensionChoosesTheFormatAndFailuresLeaveNothing) {
  TempDir dir("dance-file");
  const RestSkeleton skeleton = Skeleton();
  const MotionFrames motion = Motion(3);
  EXPECT_OK(WriteDanceFile(dir.File("a.BVH"), skeleton, motion, 60));
  EXPECT_OK(WriteDanceFile(dir.File("a.glb"), skeleton, motion, 60));
  ASSERT_OK_AND_ASSIGN(const std::string glb, ReadFile(dir.File("a.glb")));
  EXPECT_EQ(glb.substr(0, 4), "glTF");
  EXPECT_THAT(WriteDanceFile(dir.File("a.fbx"), skeleton, motion, 60),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("expected .bvh or .glb")));
  EXPECT_FALSE(PathExists(dir.File("a.fbx")));
  EXPECT_THAT(WriteDanceFile(dir.File("no/such/dir/a.bvh"), skeleton, motion, 60),
              StatusIs(absl::StatusCode::kNotFound));
}

}  // namespace
}  // namespace bailando::motion
