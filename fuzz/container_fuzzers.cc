// libFuzzer targets for the two containers read from files a user hands over: `.npy` (feature
// files for the client and the CLI, reference data) and safetensors (model weights). Built twice,
// as npy_fuzzer (BAILANDO_FUZZ_NPY) and safetensors_fuzzer. Any Status is fine; crashes, sanitizer
// reports, timeouts and leaks are findings. container_seed_corpus writes their seed files.
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "core/common/npy.h"
#include "core/model/safetensors.h"

namespace {

#ifdef BAILANDO_FUZZ_NPY
void FuzzOne(const uint8_t* data, size_t size) {
  absl::StatusOr<bailando::NpyArray> array = bailando::ParseNpy(absl::MakeConstSpan(data, size));
  if (!array.ok()) return;
  (void)array->ToFloat();  // every conversion reads every element
  (void)array->ToInt64();
  (void)bailando::SerializeNpy(*array);
}
#else
void FuzzOne(const uint8_t* data, size_t size) {
  absl::StatusOr<std::shared_ptr<bailando::model::SafetensorsFile> > file =
      bailando::model::SafetensorsFile::FromBytes(std::vector<uint8_t>(data, data + size), "fuzz");
  if (!file.ok()) return;
  uint64_t sum = 0;  // touch every validated byte range
  for (const bailando::model::SafetensorsEntry& entry : (*file)->entries()) {
    const uint8_t* bytes = (*file)->data(entry);
    for (uint64_t i = 0; i < entry.byte_size; ++i) sum += bytes[i];
  }
  volatile uint64_t sink = sum;
  (void)sink;
}
#endif

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzOne(data, size);
  return 0;
}
