// Incremental float32 .npy writer (see npy_stream_writer.h).
#include "core/common/npy_stream_writer.h"

#include "absl/strings/str_cat.h"
#include "core/common/npy.h"
#include "core/common/status_macros.h"

namespace bailando {
namespace {

// Room for the dict of any (rows, *row_shape) this project writes.
constexpr size_t kHeaderBytes = 128;

std::string Header(int64_t rows, const std::vector<int64_t>& row_shape) {
  std::vector<int64_t> shape = {rows};
  shape.insert(shape.end(), row_shape.begin(), row_shape.end());
  return NpyHeader(NpyDtype::kFloat32, shape, kHeaderBytes);
}

}  // namespace

absl::Status NpyStreamWriter::Open(const std::string& path, std::vector<int64_t> row_shape) {
  Abort();
  row_shape_ = std::move(row_shape);
  row_size_ = 1;
  for (int64_t d : row_shape_) row_size_ *= d;
  rows_ = 0;
  ASSIGN_OR_RETURN(AtomicFileWriter file, AtomicFileWriter::Open(path));
  file_.emplace(std::move(file));
  const std::string header = Header(0, row_shape_);
  if (header.size() != kHeaderBytes) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": row shape too large for a .npy stream"));
  }
  return file_->Write(header);
}

absl::Status NpyStreamWriter::Append(absl::Span<const float> values) {
  if (!file_) return absl::FailedPreconditionError("NpyStreamWriter: not open");
  if (row_size_ == 0 || values.size() % static_cast<size_t>(row_size_) != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat(values.size(), " values are not whole rows of ", row_size_));
  }
  // .npy is little-endian; so is every platform this project targets (x86-64, aarch64).
  RETURN_IF_ERROR(file_->Write(values.data(), values.size() * sizeof(float)));
  rows_ += static_cast<int64_t>(values.size()) / row_size_;
  return absl::OkStatus();
}

absl::Status NpyStreamWriter::Close() {
  if (!file_) return absl::FailedPreconditionError("NpyStreamWriter: not open");
  const std::string header = Header(rows_, row_shape_);
  absl::Status status = header.size() == kHeaderBytes
                            ? file_->WriteAt(0, header)
                            : absl::OutOfRangeError(absl::StrCat(file_->path(), ": too many rows"));
  if (status.ok()) status = file_->Commit();
  file_.reset();
  return status;
}

void NpyStreamWriter::Abort() { file_.reset(); }

}  // namespace bailando
