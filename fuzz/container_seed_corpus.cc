// Writes the seed corpora of npy_fuzzer and safetensors_fuzzer: a few small valid files of each
// format (several dtypes and shapes), from which the fuzzer mutates.
//   container_seed_corpus NPY_DIR SAFETENSORS_DIR
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "core/common/npy.h"
#include "core/model/safetensors.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s NPY_DIR SAFETENSORS_DIR\n", argv[0]);
    return 2;
  }
  const std::string npy_dir = argv[1], st_dir = argv[2];
  const std::vector<float> floats = {0.5f, -1.0f, 2.0f, 3.5f, 4.0f, -5.25f};
  const std::vector<int64_t> ints = {1, 2, 3, 4};
  bool ok = true;
  ok &= bailando::WriteNpy(npy_dir + "/f32_2x3.npy",
                           bailando::MakeNpy(absl::MakeConstSpan(floats), {2, 3}))
            .ok();
  ok &=
      bailando::WriteNpy(npy_dir + "/i64_4.npy", bailando::MakeNpy(absl::MakeConstSpan(ints), {4}))
          .ok();
  const auto bytes_of = [](const auto& v) {
    return absl::MakeConstSpan(reinterpret_cast<const uint8_t*>(v.data()), v.size() * sizeof(v[0]));
  };
  ok &= bailando::model::WriteSafetensors(
            st_dir + "/two.safetensors",
            {{"a.weight", bailando::model::TensorDtype::kF32, {2, 3}, bytes_of(floats)},
             {"b.index", bailando::model::TensorDtype::kI64, {4}, bytes_of(ints)}},
            {{"format", "pt"}})
            .ok();
  if (!ok) {
    std::fprintf(stderr, "container_seed_corpus: writing the seeds failed\n");
    return 1;
  }
  return 0;
}
