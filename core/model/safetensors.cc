// Safetensors reader (mmap + validation) and writer.
#include "core/model/safetensors.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/common/file_io.h"
#include "core/common/status_macros.h"
#include "nlohmann/json.hpp"

namespace bailando::model {
namespace {

using Json = nlohmann::json;

// A header larger than this is not a model header but garbage (the biggest real ones are ~100 kB).
constexpr uint64_t kMaxHeaderBytes = 64ull << 20;
constexpr int kMaxRank = 8;

struct DtypeSpelling {
  const char* name;
  TensorDtype dtype;
  size_t size;
};
constexpr DtypeSpelling kDtypes[] = {
    {"F32", TensorDtype::kF32, 4},   {"F16", TensorDtype::kF16, 2}, {"BF16", TensorDtype::kBF16, 2},
    {"F64", TensorDtype::kF64, 8},   {"I64", TensorDtype::kI64, 8}, {"I32", TensorDtype::kI32, 4},
    {"I16", TensorDtype::kI16, 2},   {"I8", TensorDtype::kI8, 1},   {"U8", TensorDtype::kU8, 1},
    {"BOOL", TensorDtype::kBool, 1},
};

absl::Status Corrupt(const std::string& origin, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat(origin, ": ", what));
}

}  // namespace

const char* TensorDtypeName(TensorDtype dtype) {
  for (const auto& d : kDtypes) {
    if (d.dtype == dtype) return d.name;
  }
  return "?";
}

size_t TensorDtypeSize(TensorDtype dtype) {
  for (const auto& d : kDtypes) {
    if (d.dtype == dtype) return d.size;
  }
  return 0;
}

int64_t SafetensorsEntry::num_elements() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

std::string SafetensorsEntry::ShapeString() const {
  return absl::StrCat("[", absl::StrJoin(shape, ", "), "]");
}

SafetensorsFile::~SafetensorsFile() {
  if (mapping_ != nullptr) munmap(mapping_, size_);
}

absl::StatusOr<std::shared_ptr<SafetensorsFile>> SafetensorsFile::Open(const std::string& path) {
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return FileError(path, "cannot open", errno);
  struct stat st;
  if (fstat(fd, &st) != 0) {
    const int error = errno;
    ::close(fd);
    return FileError(path, "cannot stat", error);
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    return absl::InvalidArgumentError(absl::StrCat(path, ": not a regular file"));
  }
  std::shared_ptr<SafetensorsFile> file(new SafetensorsFile());
  file->origin_ = path;
  file->size_ = static_cast<uint64_t>(st.st_size);
  if (file->size_ < 8) {
    ::close(fd);
    return Corrupt(path, absl::StrCat("truncated: ", file->size_,
                                      " bytes, the 8-byte header length is missing"));
  }
  void* mapping = mmap(nullptr, file->size_, PROT_READ | PROT_WRITE, MAP_PRIVATE, fd, 0);
  const int error = errno;
  ::close(fd);
  if (mapping == MAP_FAILED) return FileError(path, "cannot map", error);
  file->mapping_ = mapping;
  file->base_ = static_cast<const uint8_t*>(mapping);
  RETURN_IF_ERROR(file->Parse());
  return file;
}

absl::StatusOr<std::shared_ptr<SafetensorsFile>> SafetensorsFile::FromBytes(
    std::vector<uint8_t> bytes, const std::string& origin) {
  std::shared_ptr<SafetensorsFile> file(new SafetensorsFile());
  file->origin_ = origin;
  file->owned_ = std::move(bytes);
  file->base_ = file->owned_.data();
  file->size_ = file->owned_.size();
  if (file->size_ < 8) {
    return Corrupt(origin, absl::StrCat("truncated: ", file->size_,
                                        " bytes, the 8-byte header length is missing"));
  }
  RETURN_IF_ERROR(file->Parse());
  return file;
}

absl::Status SafetensorsFile::Parse() {
  uint64_t header_len = 0;
  for (int i = 7; i >= 0; --i) header_len = (header_len << 8) | base_[i];
  if (header_len > size_ - 8) {
    return Corrupt(origin_, absl::StrCat("header length ", header_len,
                                         " (bytes 0..7) runs past the end of the ", size_,
                                         "-byte file (truncated or not a safetensors file)"));
  }
  if (header_len > kMaxHeaderBytes) {
    return Corrupt(origin_, absl::StrCat("header length ", header_len, " is implausibly large"));
  }
  if (header_len < 2) return Corrupt(origin_, "header at byte 8 is too short to be a JSON object");
  const char* header_begin = reinterpret_cast<const char*>(base_ + 8);
  const uint64_t data_begin = 8 + header_len;
  const uint64_t data_size = size_ - data_begin;

  // Detect duplicate top-level keys, which nlohmann would silently merge.
  std::set<std::string> seen_keys;
  std::string duplicate;
  Json::parser_callback_t callback = [&](int depth, Json::parse_event_t event, Json& parsed) {
    if (depth == 1 && event == Json::parse_event_t::key) {
      std::string key = parsed.get<std::string>();
      if (!seen_keys.insert(key).second && duplicate.empty()) duplicate = key;
    }
    return true;
  };
  Json header =
      Json::parse(header_begin, header_begin + header_len, callback, /*allow_exceptions=*/false);
  if (header.is_discarded()) {
    return Corrupt(origin_, absl::StrCat("header (bytes 8..", data_begin, ") is not valid JSON"));
  }
  if (!header.is_object()) return Corrupt(origin_, "header is not a JSON object");
  if (!duplicate.empty())
    return Corrupt(origin_, absl::StrCat("header names tensor '", duplicate, "' twice"));

  for (auto it = header.begin(); it != header.end(); ++it) {
    const std::string& name = it.key();
    const Json& value = it.value();
    if (name == "__metadata__") {
      if (!value.is_object()) return Corrupt(origin_, "__metadata__ is not an object");
      for (auto m = value.begin(); m != value.end(); ++m) {
        if (!m.value().is_string()) {
          return Corrupt(origin_,
                         absl::StrCat("__metadata__ value '", m.key(), "' is not a string"));
        }
        metadata_[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    auto bad = [&](const std::string& what) {
      return Corrupt(origin_, absl::StrCat("tensor '", name, "': ", what));
    };
    if (name.empty()) return Corrupt(origin_, "a tensor has an empty name");
    if (!value.is_object()) return bad("entry is not an object");
    SafetensorsEntry entry;
    entry.name = name;
    auto dtype_it = value.find("dtype");
    if (dtype_it == value.end() || !dtype_it->is_string()) return bad("missing string 'dtype'");
    const std::string dtype_name = dtype_it->get<std::string>();
    bool known = false;
    for (const auto& d : kDtypes) {
      if (dtype_name == d.name) {
        entry.dtype = d.dtype;
        known = true;
      }
    }
    if (!known) return bad(absl::StrCat("unknown dtype '", dtype_name, "'"));
    auto shape_it = value.find("shape");
    if (shape_it == value.end() || !shape_it->is_array()) return bad("missing array 'shape'");
    if (shape_it->size() > kMaxRank)
      return bad(absl::StrCat("rank ", shape_it->size(), " exceeds ", kMaxRank));
    uint64_t numel = 1;
    for (const Json& d : *shape_it) {
      if (!d.is_number_integer() || d.get<int64_t>() < 0)
        return bad("shape entries must be non-negative integers");
      uint64_t dim = d.get<uint64_t>();
      if (dim != 0 && numel > std::numeric_limits<uint64_t>::max() / 16 / dim)
        return bad("shape overflows");
      numel *= dim;
      entry.shape.push_back(static_cast<int64_t>(dim));
    }
    auto offsets_it = value.find("data_offsets");
    if (offsets_it == value.end() || !offsets_it->is_array() || offsets_it->size() != 2 ||
        !(*offsets_it)[0].is_number_unsigned() || !(*offsets_it)[1].is_number_unsigned()) {
      return bad("'data_offsets' must be two non-negative integers");
    }
    uint64_t begin = (*offsets_it)[0].get<uint64_t>();
    uint64_t end = (*offsets_it)[1].get<uint64_t>();
    if (begin > end) return bad(absl::StrCat("data_offsets [", begin, ", ", end, "] are reversed"));
    if (end > data_size) {
      return bad(absl::StrCat("data ends at file byte ", data_begin + end, " but the file has ",
                              size_, " bytes (truncated)"));
    }
    entry.byte_size = numel * TensorDtypeSize(entry.dtype);
    if (end - begin != entry.byte_size) {
      return bad(absl::StrCat("shape ", entry.ShapeString(), " of ", dtype_name, " needs ",
                              entry.byte_size, " bytes but data_offsets [", begin, ", ", end,
                              "] hold ", end - begin));
    }
    entry.offset = data_begin + begin;
    entries_.push_back(std::move(entry));
  }

  std::sort(
      entries_.begin(), entries_.end(),
      [](const SafetensorsEntry& a, const SafetensorsEntry& b) { return a.offset < b.offset; });
  uint64_t expected = data_begin;
  for (size_t i = 0; i < entries_.size(); ++i) {
    const SafetensorsEntry& e = entries_[i];
    if (e.offset < expected) {
      return Corrupt(origin_, absl::StrCat("tensor '", e.name, "' at file byte ", e.offset,
                                           " overlaps the previous tensor (which ends at byte ",
                                           expected, ")"));
    }
    if (e.offset > expected) {
      return Corrupt(origin_, absl::StrCat("bytes ", expected, "..", e.offset, " before tensor '",
                                           e.name, "' belong to no tensor"));
    }
    expected = e.offset + e.byte_size;
    index_[e.name] = i;
  }
  if (expected != size_) {
    return Corrupt(
        origin_, absl::StrCat("bytes ", expected, "..", size_, " at the end belong to no tensor"));
  }
  return absl::OkStatus();
}

void SafetensorsFile::Prefault() const {
  // Read-only population: private pages stay shared with the page cache until written. Kernels
  // before 5.14 reject the advice (EINVAL); the pages then fault in on first access as usual.
  if (mapping_ != nullptr) madvise(mapping_, size_, MADV_POPULATE_READ);
}

void SafetensorsFile::Release(const SafetensorsEntry& entry) const {
  Release(base_ + entry.offset, entry.byte_size);
}

void SafetensorsFile::Release(const void* data, uint64_t bytes) const {
  if (mapping_ == nullptr) return;
  const auto* first = static_cast<const uint8_t*>(data);
  if (first < base_ || first + bytes > base_ + size_) return;
  const uint64_t offset = static_cast<uint64_t>(first - base_);
  const uint64_t page = static_cast<uint64_t>(sysconf(_SC_PAGESIZE));
  const uint64_t begin = (offset + page - 1) / page * page;
  const uint64_t end = (offset + bytes) / page * page;
  if (end <= begin) return;
  // Advice only: if the kernel refuses, the pages simply stay resident.
  madvise(static_cast<uint8_t*>(mapping_) + begin, end - begin, MADV_DONTNEED);
}

const SafetensorsEntry* SafetensorsFile::Find(const std::string& name) const {
  auto it = index_.find(name);
  return it == index_.end() ? nullptr : &entries_[it->second];
}

absl::Status WriteSafetensors(const std::string& path,
                              const std::vector<SafetensorsTensor>& tensors,
                              const std::map<std::string, std::string>& metadata) {
  std::vector<const SafetensorsTensor*> order;
  std::set<std::string> names;
  for (const auto& t : tensors) {
    if (t.name.empty() || t.name == "__metadata__") {
      return absl::InvalidArgumentError(
          absl::StrCat("safetensors: invalid tensor name '", t.name, "'"));
    }
    if (!names.insert(t.name).second) {
      return absl::InvalidArgumentError(
          absl::StrCat("safetensors: tensor '", t.name, "' given twice"));
    }
    uint64_t numel = 1;
    for (int64_t d : t.shape) {
      if (d < 0)
        return absl::InvalidArgumentError(
            absl::StrCat("safetensors: tensor '", t.name, "' has a negative dim"));
      numel *= static_cast<uint64_t>(d);
    }
    if (numel * TensorDtypeSize(t.dtype) != t.bytes.size()) {
      return absl::InvalidArgumentError(absl::StrCat("safetensors: tensor '", t.name, "' has ",
                                                     t.bytes.size(), " bytes, its shape needs ",
                                                     numel * TensorDtypeSize(t.dtype)));
    }
    order.push_back(&t);
  }
  std::stable_sort(order.begin(), order.end(),
                   [](const SafetensorsTensor* a, const SafetensorsTensor* b) {
                     return TensorDtypeSize(a->dtype) > TensorDtypeSize(b->dtype);
                   });
  Json header = Json::object();
  if (!metadata.empty()) header["__metadata__"] = metadata;
  uint64_t offset = 0;
  for (const SafetensorsTensor* t : order) {
    header[t->name] = {{"dtype", TensorDtypeName(t->dtype)},
                       {"shape", t->shape},
                       {"data_offsets", {offset, offset + t->bytes.size()}}};
    offset += t->bytes.size();
  }
  std::string header_text = header.dump();
  header_text.append((8 - header_text.size() % 8) % 8, ' ');

  ASSIGN_OR_RETURN(AtomicFileWriter out, AtomicFileWriter::Open(path));
  uint8_t len_bytes[8];
  const uint64_t len = header_text.size();
  for (int i = 0; i < 8; ++i) len_bytes[i] = static_cast<uint8_t>(len >> (8 * i));
  RETURN_IF_ERROR(out.Write(len_bytes, 8));
  RETURN_IF_ERROR(out.Write(header_text));
  for (const SafetensorsTensor* t : order)
    RETURN_IF_ERROR(out.Write(t->bytes.data(), t->bytes.size()));
  return out.Commit();
}

}  // namespace bailando::model
