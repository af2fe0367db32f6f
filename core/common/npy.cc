// .npy parsing/serialisation. Spec: numpy/lib/format.py (NEP 1); only little-endian types.
#include "core/common/npy.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "core/common/file_io.h"
#include "core/common/status_macros.h"

namespace bailando {
namespace {

constexpr char kMagic[] = "\x93NUMPY";
constexpr size_t kMagicLen = 6;
// Refuse absurd headers/arrays rather than allocating them (a 4 GiB header is never legitimate).
constexpr size_t kMaxHeaderLen = 1 << 20;

struct DtypeInfo {
  const char* descr;
  NpyDtype dtype;
};
constexpr DtypeInfo kDtypes[] = {
    {"f4", NpyDtype::kFloat32}, {"f8", NpyDtype::kFloat64}, {"i8", NpyDtype::kInt64},
    {"i4", NpyDtype::kInt32},   {"i2", NpyDtype::kInt16},   {"u1", NpyDtype::kUInt8},
    {"b1", NpyDtype::kBool},
};

// Finds the value text following 'key': in a Python dict literal.
absl::StatusOr<absl::string_view> DictValue(absl::string_view header, absl::string_view key) {
  std::string quoted1 = absl::StrCat("'", key, "'");
  std::string quoted2 = absl::StrCat("\"", key, "\"");
  size_t pos = header.find(quoted1);
  size_t len = quoted1.size();
  if (pos == absl::string_view::npos) {
    pos = header.find(quoted2);
    len = quoted2.size();
  }
  if (pos == absl::string_view::npos) {
    return absl::InvalidArgumentError(absl::StrCat("npy header has no '", key, "' entry"));
  }
  absl::string_view rest = absl::StripLeadingAsciiWhitespace(header.substr(pos + len));
  if (rest.empty() || rest[0] != ':') {
    return absl::InvalidArgumentError(absl::StrCat("npy header: no ':' after '", key, "'"));
  }
  return absl::StripLeadingAsciiWhitespace(rest.substr(1));
}

absl::StatusOr<NpyDtype> ParseDescr(absl::string_view value) {
  if (value.empty() || (value[0] != '\'' && value[0] != '"')) {
    return absl::InvalidArgumentError(
        "npy header: 'descr' is not a string (structured dtypes are not supported)");
  }
  size_t end = value.find(value[0], 1);
  if (end == absl::string_view::npos)
    return absl::InvalidArgumentError("npy header: unterminated 'descr'");
  absl::string_view descr = value.substr(1, end - 1);
  if (descr.size() != 3) {
    return absl::InvalidArgumentError(absl::StrCat("npy dtype '", descr, "' is not supported"));
  }
  char order = descr[0];
  if (order == '>') {
    return absl::InvalidArgumentError(
        absl::StrCat("npy dtype '", descr, "' is big-endian; only little-endian is supported"));
  }
  if (order != '<' && order != '|' && order != '=') {
    return absl::InvalidArgumentError(
        absl::StrCat("npy dtype '", descr, "' has an unknown byte order"));
  }
  for (const auto& info : kDtypes) {
    if (descr.substr(1) == info.descr) return info.dtype;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("npy dtype '", descr,
                   "' is not supported (float32, float64, int64, int32, int16, uint8, bool)"));
}

absl::StatusOr<std::vector<int64_t>> ParseShape(absl::string_view value) {
  if (value.empty() || value[0] != '(')
    return absl::InvalidArgumentError("npy header: 'shape' is not a tuple");
  size_t end = value.find(')');
  if (end == absl::string_view::npos)
    return absl::InvalidArgumentError("npy header: unterminated 'shape'");
  std::vector<int64_t> shape;
  for (absl::string_view part : absl::StrSplit(value.substr(1, end - 1), ',')) {
    part = absl::StripAsciiWhitespace(part);
    if (part.empty()) continue;
    // numpy may write Python 2 longs as "3L".
    if (!part.empty() && (part.back() == 'L' || part.back() == 'l')) part.remove_suffix(1);
    int64_t dim = 0;
    if (!absl::SimpleAtoi(part, &dim) || dim < 0) {
      return absl::InvalidArgumentError(absl::StrCat("npy header: bad shape entry '", part, "'"));
    }
    shape.push_back(dim);
  }
  return shape;
}

template <typename T>
T LoadLE(const uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));  // x86-64 and aarch64 are little-endian
  return v;
}

template <typename Out>
std::vector<Out> Convert(const NpyArray& a) {
  const int64_t n = a.num_elements();
  std::vector<Out> out(static_cast<size_t>(n));
  const uint8_t* p = a.data.data();
  const size_t w = NpyDtypeSize(a.dtype);
  for (int64_t i = 0; i < n; ++i, p += w) {
    switch (a.dtype) {
      case NpyDtype::kFloat32:
        out[i] = static_cast<Out>(LoadLE<float>(p));
        break;
      case NpyDtype::kFloat64:
        out[i] = static_cast<Out>(LoadLE<double>(p));
        break;
      case NpyDtype::kInt64:
        out[i] = static_cast<Out>(LoadLE<int64_t>(p));
        break;
      case NpyDtype::kInt32:
        out[i] = static_cast<Out>(LoadLE<int32_t>(p));
        break;
      case NpyDtype::kInt16:
        out[i] = static_cast<Out>(LoadLE<int16_t>(p));
        break;
      case NpyDtype::kUInt8:
        out[i] = static_cast<Out>(*p);
        break;
      case NpyDtype::kBool:
        out[i] = static_cast<Out>(*p != 0);
        break;
    }
  }
  return out;
}

// Reorders Fortran-order bytes into C order.
std::vector<uint8_t> FortranToC(const std::vector<uint8_t>& src, const std::vector<int64_t>& shape,
                                size_t width) {
  std::vector<uint8_t> dst(src.size());
  const size_t rank = shape.size();
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  std::vector<int64_t> index(rank, 0);
  for (int64_t c = 0; c < n; ++c) {
    // c is the C-order linear index of `index`; compute its Fortran-order offset.
    int64_t f = 0, stride = 1;
    for (size_t d = 0; d < rank; ++d) {
      f += index[d] * stride;
      stride *= shape[d];
    }
    std::memcpy(&dst[c * width], &src[f * width], width);
    for (size_t d = rank; d-- > 0;) {
      if (++index[d] < shape[d]) break;
      index[d] = 0;
    }
  }
  return dst;
}

}  // namespace

const char* NpyDtypeName(NpyDtype dtype) {
  switch (dtype) {
    case NpyDtype::kFloat32:
      return "float32";
    case NpyDtype::kFloat64:
      return "float64";
    case NpyDtype::kInt64:
      return "int64";
    case NpyDtype::kInt32:
      return "int32";
    case NpyDtype::kInt16:
      return "int16";
    case NpyDtype::kUInt8:
      return "uint8";
    case NpyDtype::kBool:
      return "bool";
  }
  return "?";
}

size_t NpyDtypeSize(NpyDtype dtype) {
  switch (dtype) {
    case NpyDtype::kFloat32:
      return 4;
    case NpyDtype::kFloat64:
      return 8;
    case NpyDtype::kInt64:
      return 8;
    case NpyDtype::kInt32:
      return 4;
    case NpyDtype::kInt16:
      return 2;
    case NpyDtype::kUInt8:
      return 1;
    case NpyDtype::kBool:
      return 1;
  }
  return 1;
}

int64_t NpyArray::num_elements() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

std::string NpyArray::ShapeString() const {
  if (shape.size() == 1) return absl::StrCat("(", shape[0], ",)");
  return absl::StrCat("(", absl::StrJoin(shape, ", "), ")");
}

std::vector<float> NpyArray::ToFloat() const { return Convert<float>(*this); }
std::vector<double> NpyArray::ToDouble() const { return Convert<double>(*this); }

absl::StatusOr<std::vector<int64_t>> NpyArray::ToInt64() const {
  if (dtype == NpyDtype::kFloat32 || dtype == NpyDtype::kFloat64) {
    std::vector<double> v = ToDouble();
    std::vector<int64_t> out(v.size());
    for (size_t i = 0; i < v.size(); ++i) {
      if (!std::isfinite(v[i]) || v[i] != std::floor(v[i]) || std::fabs(v[i]) > 9.0e18) {
        return absl::InvalidArgumentError(
            absl::StrCat("element ", i, " (", v[i], ") is not an integer"));
      }
      out[i] = static_cast<int64_t>(v[i]);
    }
    return out;
  }
  return Convert<int64_t>(*this);
}

absl::StatusOr<NpyArray> ParseNpy(absl::Span<const uint8_t> bytes) {
  if (bytes.size() < kMagicLen + 4 || std::memcmp(bytes.data(), kMagic, kMagicLen) != 0) {
    return absl::InvalidArgumentError("not a .npy file (bad magic)");
  }
  const uint8_t major = bytes[6];
  size_t header_len = 0;
  size_t header_start = 0;
  if (major == 1) {
    header_len = bytes[8] | (bytes[9] << 8);
    header_start = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) return absl::InvalidArgumentError("npy file truncated in its preamble");
    header_len = static_cast<size_t>(bytes[8]) | (static_cast<size_t>(bytes[9]) << 8) |
                 (static_cast<size_t>(bytes[10]) << 16) | (static_cast<size_t>(bytes[11]) << 24);
    header_start = 12;
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat("npy format version ", major, " is not supported"));
  }
  if (header_len > kMaxHeaderLen || header_start + header_len > bytes.size()) {
    return absl::InvalidArgumentError(absl::StrCat("npy header of ", header_len,
                                                   " bytes runs past the end of the ", bytes.size(),
                                                   "-byte file"));
  }
  absl::string_view header(reinterpret_cast<const char*>(bytes.data() + header_start), header_len);

  NpyArray array;
  absl::StatusOr<absl::string_view> v = DictValue(header, "descr");
  if (!v.ok()) return v.status();
  absl::StatusOr<NpyDtype> dtype = ParseDescr(*v);
  if (!dtype.ok()) return dtype.status();
  array.dtype = *dtype;

  v = DictValue(header, "fortran_order");
  if (!v.ok()) return v.status();
  bool fortran = false;
  if (absl::StartsWith(*v, "True")) {
    fortran = true;
  } else if (!absl::StartsWith(*v, "False")) {
    return absl::InvalidArgumentError("npy header: 'fortran_order' is neither True nor False");
  }

  v = DictValue(header, "shape");
  if (!v.ok()) return v.status();
  absl::StatusOr<std::vector<int64_t>> shape = ParseShape(*v);
  if (!shape.ok()) return shape.status();
  array.shape = std::move(*shape);

  const size_t width = NpyDtypeSize(array.dtype);
  const size_t data_start = header_start + header_len;
  const size_t available = bytes.size() - data_start;
  // Overflow-safe element count against what the file can hold.
  uint64_t n = 1;
  for (int64_t d : array.shape) {
    if (d != 0 && n > available / static_cast<uint64_t>(d)) {
      return absl::InvalidArgumentError(
          absl::StrCat("npy shape ", array.ShapeString(), " needs more data than the file holds"));
    }
    n *= static_cast<uint64_t>(d);
  }
  if (n * width > available) {
    return absl::InvalidArgumentError(absl::StrCat(
        "npy data truncated: shape ", array.ShapeString(), " ", NpyDtypeName(array.dtype),
        " needs ", n * width, " bytes from offset ", data_start, ", file has ", available));
  }
  array.data.assign(bytes.begin() + data_start, bytes.begin() + data_start + n * width);
  if (fortran && array.shape.size() > 1) array.data = FortranToC(array.data, array.shape, width);
  return array;
}

absl::StatusOr<NpyArray> ReadNpy(const std::string& path) {
  ASSIGN_OR_RETURN(const std::string bytes, ReadFile(path));
  absl::StatusOr<NpyArray> a =
      ParseNpy(absl::MakeConstSpan(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()));
  if (!a.ok())
    return absl::Status(a.status().code(), absl::StrCat(path, ": ", a.status().message()));
  return a;
}

std::string NpyHeader(NpyDtype dtype, const std::vector<int64_t>& shape, size_t min_bytes) {
  const char* descr = "<f4";
  switch (dtype) {
    case NpyDtype::kFloat32:
      descr = "<f4";
      break;
    case NpyDtype::kFloat64:
      descr = "<f8";
      break;
    case NpyDtype::kInt64:
      descr = "<i8";
      break;
    case NpyDtype::kInt32:
      descr = "<i4";
      break;
    case NpyDtype::kInt16:
      descr = "<i2";
      break;
    case NpyDtype::kUInt8:
      descr = "|u1";
      break;
    case NpyDtype::kBool:
      descr = "|b1";
      break;
  }
  const std::string dims = shape.size() == 1 ? absl::StrCat("(", shape[0], ",)")
                                             : absl::StrCat("(", absl::StrJoin(shape, ", "), ")");
  std::string dict =
      absl::StrCat("{'descr': '", descr, "', 'fortran_order': False, 'shape': ", dims, ", }");
  // Pad with spaces so that the data starts on a 64-byte boundary (and at min_bytes at least);
  // the dict ends in '\n'. Version 2.0 (4-byte length) only when the dict needs it.
  size_t preamble = 10;
  auto total = [&] {
    size_t t = std::max(preamble + dict.size() + 1, min_bytes);
    return t + (64 - t % 64) % 64;
  };
  bool v2 = total() - preamble > 65535;
  if (v2) preamble = 12;
  const size_t length = total() - preamble;
  dict.resize(length - 1, ' ');
  dict.push_back('\n');
  std::string header(kMagic, kMagicLen);
  header.push_back(v2 ? 2 : 1);
  header.push_back(0);
  for (int i = 0; i < (v2 ? 4 : 2); ++i)
    header.push_back(static_cast<char>((length >> (8 * i)) & 0xff));
  return header + dict;
}

std::vector<uint8_t> SerializeNpy(const NpyArray& array) {
  const std::string header = NpyHeader(array.dtype, array.shape);
  std::vector<uint8_t> out;
  out.reserve(header.size() + array.data.size());
  out.insert(out.end(), header.begin(), header.end());
  out.insert(out.end(), array.data.begin(), array.data.end());
  return out;
}

absl::Status WriteNpy(const std::string& path, const NpyArray& array) {
  const std::vector<uint8_t> bytes = SerializeNpy(array);
  return WriteFileAtomically(
      path, absl::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

absl::StatusOr<FloatRows> ReadFloatRows(const std::string& path,
                                        const std::vector<int64_t>& row_shape, int64_t min_rows) {
  ASSIGN_OR_RETURN(const NpyArray array, ReadNpy(path));
  int64_t row_size = 1;
  for (int64_t d : row_shape) row_size *= d;
  std::vector<int64_t> expected = {-1};
  expected.insert(expected.end(), row_shape.begin(), row_shape.end());
  const bool full = array.shape.size() == expected.size() &&
                    std::equal(row_shape.begin(), row_shape.end(), array.shape.begin() + 1);
  const bool flat = row_shape.size() > 1 && array.shape.size() == 2 && array.shape[1] == row_size;
  std::string wanted = "(N";
  for (int64_t d : row_shape) absl::StrAppend(&wanted, ", ", d);
  wanted += ")";
  if (!full && !flat) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": shape ", array.ShapeString(), ", expected ", wanted));
  }
  if (array.dtype != NpyDtype::kFloat32 && array.dtype != NpyDtype::kFloat64) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": dtype ", NpyDtypeName(array.dtype), ", expected float32 or float64"));
  }
  FloatRows out;
  out.rows = array.shape[0];
  if (out.rows < min_rows) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": ", out.rows, " rows, at least ", min_rows, " needed"));
  }
  out.values = array.ToFloat();
  for (size_t i = 0; i < out.values.size(); ++i) {
    if (!std::isfinite(out.values[i])) {
      return absl::InvalidArgumentError(absl::StrCat(
          path, ": row ", static_cast<int64_t>(i) / row_size, ", column ",
          static_cast<int64_t>(i) % row_size, " is not finite (or overflows float32)"));
    }
  }
  return out;
}

namespace {
template <typename T>
NpyArray MakeTyped(absl::Span<const T> values, std::vector<int64_t> shape, NpyDtype dtype) {
  NpyArray a;
  a.dtype = dtype;
  a.shape = std::move(shape);
  a.data.resize(values.size() * sizeof(T));
  if (!values.empty()) std::memcpy(a.data.data(), values.data(), a.data.size());
  return a;
}
}  // namespace

NpyArray MakeNpy(absl::Span<const float> values, std::vector<int64_t> shape) {
  return MakeTyped(values, std::move(shape), NpyDtype::kFloat32);
}
NpyArray MakeNpy(absl::Span<const double> values, std::vector<int64_t> shape) {
  return MakeTyped(values, std::move(shape), NpyDtype::kFloat64);
}
NpyArray MakeNpy(absl::Span<const int64_t> values, std::vector<int64_t> shape) {
  return MakeTyped(values, std::move(shape), NpyDtype::kInt64);
}

}  // namespace bailando
