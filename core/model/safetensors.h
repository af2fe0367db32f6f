// The safetensors container (https://github.com/huggingface/safetensors, format section):
// an 8-byte little-endian header length N, N bytes of JSON header, then the tensor data.
// Our own reader (memory-mapped, fully validated) and writer; no LibTorch here.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"

namespace bailando::model {

enum class TensorDtype { kF32, kF16, kBF16, kF64, kI64, kI32, kI16, kI8, kU8, kBool };

const char* TensorDtypeName(TensorDtype dtype);  // the header's spelling: "F32", "BF16", ...
size_t TensorDtypeSize(TensorDtype dtype);       // bytes per element

struct SafetensorsEntry {
  std::string name;
  TensorDtype dtype = TensorDtype::kF32;
  std::vector<int64_t> shape;
  uint64_t offset = 0;     // absolute byte offset of the data in the file
  uint64_t byte_size = 0;  // = numel * TensorDtypeSize(dtype)
  int64_t num_elements() const;
  std::string ShapeString() const;  // "[512, 768]"
};

// A parsed safetensors file whose bytes stay mapped (or owned) for the object's lifetime.
// Every entry has been validated: known dtype, non-negative shape, offsets inside the file that
// match the shape, no overlaps, no holes (as the format requires).
class SafetensorsFile {
 public:
  ~SafetensorsFile();
  SafetensorsFile(const SafetensorsFile&) = delete;
  SafetensorsFile& operator=(const SafetensorsFile&) = delete;

  // Maps `path` copy-on-write (MAP_PRIVATE): tensors built on the mapping may be modified in
  // place (training) without touching the file. Do not truncate the file while it is mapped.
  static absl::StatusOr<std::shared_ptr<SafetensorsFile>> Open(const std::string& path);
  // Parses an in-memory copy (tests, fuzzing). `origin` names the bytes in error messages.
  static absl::StatusOr<std::shared_ptr<SafetensorsFile>> FromBytes(std::vector<uint8_t> bytes,
                                                                    const std::string& origin);

  const std::string& origin() const { return origin_; }
  const std::vector<SafetensorsEntry>& entries() const { return entries_; }  // in file order
  const SafetensorsEntry* Find(const std::string& name) const;               // nullptr if absent
  const std::map<std::string, std::string>& metadata() const { return metadata_; }
  // Start of an entry's bytes (aligned to the entry's element size only if the file is).
  const uint8_t* data(const SafetensorsEntry& entry) const { return base_ + entry.offset; }
  uint64_t file_size() const { return size_; }
  const uint8_t* bytes() const { return base_; }  // byte 0 of the file (page-aligned if mapped)
  // Maps every page of an Open'ed file now, in one call (MADV_POPULATE_READ), instead of one
  // page fault per few pages on first access; for readers about to read every byte. Advice only.
  void Prefault() const;
  // Drops the memory pages that lie wholly inside `entry`'s bytes (Open'ed files only; no-op for
  // in-memory ones). Reading them again re-reads the file, so data() stays valid; for a loader
  // that copied or widened the entry and keeps no view of it, so that the bytes are not resident
  // twice. Only for entries nobody has modified in place: a modified page reverts to the file.
  void Release(const SafetensorsEntry& entry) const;
  // The same for the pages wholly inside [data, data + bytes) (no-op outside the mapping): for a
  // consumer that converted a tensor viewing the mapping and no longer reads it (the step
  // engine's packed layers).
  void Release(const void* data, uint64_t bytes) const;

 private:
  SafetensorsFile() = default;
  absl::Status Parse();

  std::string origin_;
  const uint8_t* base_ = nullptr;
  uint64_t size_ = 0;
  void* mapping_ = nullptr;     // mmap'ed region (Open), or
  std::vector<uint8_t> owned_;  // owned bytes (FromBytes)
  std::vector<SafetensorsEntry> entries_;
  std::map<std::string, size_t> index_;
  std::map<std::string, std::string> metadata_;
};

// One tensor to write: raw little-endian element bytes of `dtype` in C order.
struct SafetensorsTensor {
  std::string name;
  TensorDtype dtype = TensorDtype::kF32;
  std::vector<int64_t> shape;
  absl::Span<const uint8_t> bytes;
};

// Writes a safetensors file (atomically: temporary file + rename). Tensors are laid out by
// decreasing element size, in the given order within a size (callers choose which tensors lie
// back to back), and the header is padded to 8 bytes, so every tensor is aligned to its element
// size.
absl::Status WriteSafetensors(const std::string& path,
                              const std::vector<SafetensorsTensor>& tensors,
                              const std::map<std::string, std::string>& metadata);

}  // namespace bailando::model
