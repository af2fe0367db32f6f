// glTF writer (see gltf_writer.h).
#include "core/motion/gltf_writer.h"

#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <sstream>

#include "core/common/smpl_skeleton.h"

namespace bailando::motion {
namespace {

using Eigen::Vector3d;

// Capsule tessellation: segments around the bone, rings per hemisphere.
constexpr int kSegments = 12;
constexpr int kRings = 4;

// Radius of the capsule drawn for the bone parent(j) -> j, metres.
double BoneRadius(int joint) {
  switch (joint) {
    case kLeftHip:
    case kRightHip:
      return 0.06;
    case kSpine1:
    case kSpine2:
    case kSpine3:
      return 0.09;
    case kLeftKnee:
    case kRightKnee:
      return 0.065;  // thigh
    case kLeftAnkle:
    case kRightAnkle:
      return 0.05;  // shin
    case kLeftFoot:
    case kRightFoot:
      return 0.04;
    case kNeck:
      return 0.05;
    case kLeftCollar:
    case kRightCollar:
    case kHead:
      return 0.045;
    case kLeftShoulder:
    case kRightShoulder:
      return 0.05;
    case kLeftElbow:
    case kRightElbow:
      return 0.045;  // upper arm
    case kLeftWrist:
    case kRightWrist:
      return 0.038;  // forearm
    default:
      return 0.035;  // hands
  }
}
constexpr double kHeadRadius = 0.1;

struct Mesh {
  std::vector<float> positions, normals, colours;  // (V, 3), (V, 3), (V, 4)
  std::vector<uint8_t> joints;                     // (V, 4)
  std::vector<float> weights;                      // (V, 4)
  std::vector<uint32_t> indices;

  // A capsule from a to b (rest positions) bound to `joint`; a sphere when a == b. Triangles are
  // counter-clockwise seen from outside (glTF's front faces), and each pole is one vertex.
  void AddCapsule(const Vector3d& a, const Vector3d& b, double radius, int joint) {
    Vector3d axis = b - a;
    const double length = axis.norm();
    axis = length > 1e-9 ? Vector3d(axis / length) : Vector3d::UnitY();
    const Vector3d u = axis.unitOrthogonal(), v = axis.cross(u);
    const int side = JointSide(joint);
    const std::array<float, 4> colour = {side > 0   ? 0.25f
                                         : side < 0 ? 0.95f
                                                    : 0.8f,
                                         side > 0   ? 0.5f
                                         : side < 0 ? 0.55f
                                                    : 0.8f,
                                         side > 0   ? 0.95f
                                         : side < 0 ? 0.2f
                                                    : 0.82f,
                                         1.0f};
    auto vertex = [&](const Vector3d& centre, const Vector3d& normal) {
      const Vector3d p = centre + radius * normal;
      for (int c = 0; c < 3; ++c) {
        positions.push_back(static_cast<float>(p[c]));
        normals.push_back(static_cast<float>(normal[c]));
      }
      colours.insert(colours.end(), colour.begin(), colour.end());
      joints.insert(joints.end(), {static_cast<uint8_t>(joint), 0, 0, 0});
      weights.insert(weights.end(), {1.0f, 0.0f, 0.0f, 0.0f});
      return static_cast<uint32_t>(positions.size() / 3 - 1);
    };
    // Rings between the poles: angle from -axis and centre. The equator ring appears at both
    // ends of the cylinder, once only for a sphere.
    std::vector<std::pair<double, Vector3d>> rings;
    for (int r = 1; r <= kRings; ++r) rings.push_back({kPi / 2 * r / kRings, a});
    for (int r = length > 1e-9 ? 0 : 1; r < kRings; ++r) {
      rings.push_back({kPi / 2 + kPi / 2 * r / kRings, b});
    }
    const uint32_t bottom = vertex(a, -axis);
    std::vector<uint32_t> first_of_ring;
    for (const auto& [angle, centre] : rings) {
      first_of_ring.push_back(static_cast<uint32_t>(positions.size() / 3));
      for (int s = 0; s < kSegments; ++s) {
        const double t = 2 * kPi * s / kSegments;
        vertex(centre,
               -std::cos(angle) * axis + std::sin(angle) * (std::cos(t) * u + std::sin(t) * v));
      }
    }
    const uint32_t top = vertex(b, axis);
    auto at = [&](size_t ring, int s) { return first_of_ring[ring] + (s % kSegments); };
    for (int s = 0; s < kSegments; ++s) {
      indices.insert(indices.end(), {bottom, at(0, s + 1), at(0, s)});
      for (size_t r = 0; r + 1 < rings.size(); ++r) {
        const uint32_t i0 = at(r, s), i1 = at(r, s + 1), j0 = at(r + 1, s), j1 = at(r + 1, s + 1);
        indices.insert(indices.end(), {i0, i1, j0, i1, j1, j0});
      }
      indices.insert(indices.end(), {at(rings.size() - 1, s), at(rings.size() - 1, s + 1), top});
    }
  }
};

// Appends `bytes` to the model's one buffer as a new bufferView (4-byte aligned); returns it.
int AddView(tinygltf::Model& model, const void* bytes, size_t size, int target) {
  std::vector<unsigned char>& data = model.buffers[0].data;
  while (data.size() % 4 != 0) data.push_back(0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = data.size();
  view.byteLength = size;
  if (target != 0) view.target = target;
  const auto* p = static_cast<const unsigned char*>(bytes);
  data.insert(data.end(), p, p + size);
  model.bufferViews.push_back(view);
  return static_cast<int>(model.bufferViews.size()) - 1;
}

template <typename T>
int AddAccessor(tinygltf::Model& model, const std::vector<T>& values, int component_type, int type,
                int components, int target, bool with_bounds) {
  tinygltf::Accessor accessor;
  accessor.bufferView = AddView(model, values.data(), values.size() * sizeof(T), target);
  accessor.byteOffset = 0;
  accessor.componentType = component_type;
  accessor.type = type;
  accessor.count = values.size() / components;
  if (with_bounds) {  // required for POSITION and animation inputs
    accessor.minValues.assign(components, std::numeric_limits<double>::infinity());
    accessor.maxValues.assign(components, -std::numeric_limits<double>::infinity());
    for (size_t i = 0; i < values.size(); ++i) {
      double& lo = accessor.minValues[i % components];
      double& hi = accessor.maxValues[i % components];
      lo = std::min(lo, static_cast<double>(values[i]));
      hi = std::max(hi, static_cast<double>(values[i]));
    }
  }
  model.accessors.push_back(accessor);
  return static_cast<int>(model.accessors.size()) - 1;
}

// Joint nodes 0..23 (node index = SMPL joint index), each at its rest offset from its parent.
void AddJointNodes(tinygltf::Model& model, const RestSkeleton& skeleton) {
  for (int j = 0; j < kNumJoints; ++j) {
    tinygltf::Node node;
    node.name = kSmplJointNames[j];
    if (j > 0)
      node.translation = {skeleton.offsets[j][0], skeleton.offsets[j][1], skeleton.offsets[j][2]};
    node.children = SmplChildren(j);
    model.nodes.push_back(node);
  }
}

// Mesh 0 and material 0: the figure in the rest pose, each part bound to the joint whose rotation
// moves it.
void AddFigureMesh(tinygltf::Model& model, const std::array<Vector3d, kNumJoints>& rest) {
  Mesh mesh;
  for (int j = 1; j < kNumJoints; ++j)
    mesh.AddCapsule(rest[kSmplParents[j]], rest[j], BoneRadius(j), kSmplParents[j]);
  const Vector3d head = rest[kHead] + Vector3d(0, 0.6 * kHeadRadius, 0);
  mesh.AddCapsule(head, head, kHeadRadius, kHead);

  tinygltf::Primitive primitive;
  primitive.mode = TINYGLTF_MODE_TRIANGLES;
  primitive.attributes["POSITION"] =
      AddAccessor(model, mesh.positions, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, 3,
                  TINYGLTF_TARGET_ARRAY_BUFFER, true);
  primitive.attributes["NORMAL"] =
      AddAccessor(model, mesh.normals, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, 3,
                  TINYGLTF_TARGET_ARRAY_BUFFER, false);
  primitive.attributes["COLOR_0"] =
      AddAccessor(model, mesh.colours, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, 4,
                  TINYGLTF_TARGET_ARRAY_BUFFER, false);
  primitive.attributes["JOINTS_0"] =
      AddAccessor(model, mesh.joints, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_TYPE_VEC4, 4,
                  TINYGLTF_TARGET_ARRAY_BUFFER, false);
  primitive.attributes["WEIGHTS_0"] =
      AddAccessor(model, mesh.weights, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, 4,
                  TINYGLTF_TARGET_ARRAY_BUFFER, false);
  primitive.indices =
      AddAccessor(model, mesh.indices, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR,
                  1, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER, false);
  primitive.material = 0;
  tinygltf::Material material;
  material.name = "figure";
  material.pbrMetallicRoughness.baseColorFactor = {1, 1, 1, 1};  // times COLOR_0
  material.pbrMetallicRoughness.metallicFactor = 0;
  material.pbrMetallicRoughness.roughnessFactor = 0.7;
  model.materials.push_back(material);
  tinygltf::Mesh gltf_mesh;
  gltf_mesh.name = "figure";
  gltf_mesh.primitives.push_back(primitive);
  model.meshes.push_back(gltf_mesh);
}

// Skin 0 over the joint nodes. Bind pose = rest pose with identity rotations, so each inverse
// bind matrix is a translation by minus the joint's rest position (column-major 4x4).
void AddSkin(tinygltf::Model& model, const std::array<Vector3d, kNumJoints>& rest) {
  std::vector<float> inverse_bind;
  for (int j = 0; j < kNumJoints; ++j) {
    float m[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    for (int c = 0; c < 3; ++c) m[12 + c] = static_cast<float>(-rest[j][c]);
    inverse_bind.insert(inverse_bind.end(), m, m + 16);
  }
  tinygltf::Skin skin;
  skin.name = "smpl";
  skin.inverseBindMatrices = AddAccessor(model, inverse_bind, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                         TINYGLTF_TYPE_MAT4, 16, 0, false);
  skin.skeleton = kPelvis;
  for (int j = 0; j < kNumJoints; ++j) skin.joints.push_back(j);
  model.skins.push_back(skin);
}

// The figure's node (after the joints) and scene 0 holding the pelvis and it.
void AddFigureNodeAndScene(tinygltf::Model& model) {
  tinygltf::Node figure;
  figure.name = "figure";
  figure.mesh = 0;
  figure.skin = 0;
  model.nodes.push_back(figure);
  tinygltf::Scene scene;
  scene.name = "dance";
  scene.nodes = {kPelvis, kNumJoints};
  model.scenes.push_back(scene);
  model.defaultScene = 0;
}

// Animation 0: the root's translation and every joint's rotation, one key per frame, linear.
void AddAnimation(tinygltf::Model& model, const MotionFrames& motion, double fps) {
  std::vector<float> times(static_cast<size_t>(motion.num_frames));
  for (int64_t f = 0; f < motion.num_frames; ++f) times[f] = static_cast<float>(f / fps);
  const int input =
      AddAccessor(model, times, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_SCALAR, 1, 0, true);
  tinygltf::Animation animation;
  animation.name = "dance";
  auto add_channel = [&](int node, const char* path, const std::vector<float>& values, int type,
                         int components) {
    tinygltf::AnimationSampler sampler;
    sampler.input = input;
    sampler.output =
        AddAccessor(model, values, TINYGLTF_COMPONENT_TYPE_FLOAT, type, components, 0, false);
    sampler.interpolation = "LINEAR";
    animation.samplers.push_back(sampler);
    tinygltf::AnimationChannel channel;
    channel.sampler = static_cast<int>(animation.samplers.size()) - 1;
    channel.target_node = node;
    channel.target_path = path;
    animation.channels.push_back(channel);
  };
  add_channel(kPelvis, "translation", motion.root_positions, TINYGLTF_TYPE_VEC3, 3);
  std::vector<float> rotations(static_cast<size_t>(motion.num_frames) * 4);
  for (int j = 0; j < kNumJoints; ++j) {
    for (int64_t f = 0; f < motion.num_frames; ++f) {
      std::memcpy(&rotations[f * 4], &motion.local_rotations[(f * kNumJoints + j) * 4],
                  4 * sizeof(float));
    }
    add_channel(j, "rotation", rotations, TINYGLTF_TYPE_VEC4, 4);
  }
  model.animations.push_back(animation);
}

}  // namespace

absl::StatusOr<std::string> GlbBytes(const RestSkeleton& skeleton, const MotionFrames& motion,
                                     double fps) {
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "bailando-serve";
  model.buffers.resize(1);
  const std::array<Vector3d, kNumJoints> rest = skeleton.RestPositions();
  AddJointNodes(model, skeleton);
  AddFigureMesh(model, rest);
  AddSkin(model, rest);
  AddFigureNodeAndScene(model);
  if (motion.num_frames > 0) AddAnimation(model, motion, fps);
  model.buffers[0].data.resize((model.buffers[0].data.size() + 3) / 4 * 4, 0);

  tinygltf::TinyGLTF writer;
  std::ostringstream bytes;
  if (!writer.WriteGltfSceneToStream(&model, bytes, /*prettyPrint=*/false, /*writeBinary=*/true)) {
    return absl::InternalError("tinygltf could not serialise the glTF model");
  }
  return bytes.str();
}

}  // namespace bailando::motion
