// Incremental float32 .npy writer.
#include "client/npy_stream_writer.h"

#include <cerrno>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace bailando::client {
namespace {
constexpr size_t kHeaderBytes = 128;  // magic(6) + version(2) + length(2) + dict, padded, '\n'
}  // namespace

std::string NpyFloat32Header(const std::vector<int64_t>& shape) {
  std::string dims = absl::StrJoin(shape, ", ");
  if (shape.size() == 1) dims += ",";
  std::string dict =
      absl::StrCat("{'descr': '<f4', 'fortran_order': False, 'shape': (", dims, "), }");
  const size_t dict_room = kHeaderBytes - 10;
  dict.resize(dict_room - 1, ' ');
  dict += '\n';
  std::string header("\x93NUMPY\x01\x00", 8);
  header += static_cast<char>(dict_room & 0xff);
  header += static_cast<char>(dict_room >> 8);
  return header + dict;
}

NpyStreamWriter::~NpyStreamWriter() {
  if (file_ != nullptr) Abort();
}

absl::Status NpyStreamWriter::Open(const std::string& path, std::vector<int64_t> row_shape) {
  path_ = path;
  partial_path_ = path + ".partial";
  row_shape_ = std::move(row_shape);
  row_size_ = 1;
  for (int64_t d : row_shape_) row_size_ *= d;
  rows_ = 0;
  file_ = std::fopen(partial_path_.c_str(), "wb");
  if (file_ == nullptr) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot write ", partial_path_, ": ", std::strerror(errno)));
  }
  return WriteHeader();
}

absl::Status NpyStreamWriter::WriteHeader() {
  std::vector<int64_t> shape = {rows_};
  shape.insert(shape.end(), row_shape_.begin(), row_shape_.end());
  const std::string header = NpyFloat32Header(shape);
  if (std::fseek(file_, 0, SEEK_SET) != 0 ||
      std::fwrite(header.data(), 1, header.size(), file_) != header.size() ||
      std::fseek(file_, 0, SEEK_END) != 0) {
    return absl::InternalError(
        absl::StrCat("writing ", partial_path_, " failed: ", std::strerror(errno)));
  }
  return absl::OkStatus();
}

absl::Status NpyStreamWriter::Append(absl::Span<const float> values) {
  if (file_ == nullptr) return absl::FailedPreconditionError("NpyStreamWriter: not open");
  if (row_size_ == 0 || values.size() % static_cast<size_t>(row_size_) != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat(values.size(), " values are not whole rows of ", row_size_));
  }
  // .npy is little-endian; so is every platform this project targets (x86-64, aarch64).
  if (std::fwrite(values.data(), sizeof(float), values.size(), file_) != values.size()) {
    return absl::InternalError(
        absl::StrCat("writing ", partial_path_, " failed: ", std::strerror(errno)));
  }
  rows_ += static_cast<int64_t>(values.size()) / row_size_;
  return absl::OkStatus();
}

absl::Status NpyStreamWriter::Close() {
  if (file_ == nullptr) return absl::FailedPreconditionError("NpyStreamWriter: not open");
  absl::Status header = WriteHeader();
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!header.ok() || !closed) {
    std::remove(partial_path_.c_str());
    return header.ok() ? absl::InternalError(absl::StrCat("closing ", partial_path_, " failed"))
                       : header;
  }
  if (std::rename(partial_path_.c_str(), path_.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    std::remove(partial_path_.c_str());
    return absl::InternalError(
        absl::StrCat("renaming ", partial_path_, " to ", path_, " failed: ", reason));
  }
  return absl::OkStatus();
}

void NpyStreamWriter::Abort() {
  if (file_ != nullptr) {
    std::fclose(file_);
    file_ = nullptr;
  }
  if (!partial_path_.empty()) std::remove(partial_path_.c_str());
}

}  // namespace bailando::client
