// NIfTI-1/2 checked before ITK reads it: the (gzip) stream is whole, every voxel's bytes are
// there, the geometry is finite with an invertible sform (a NaN sform aborts in vnl), and no
// float voxel is NaN or infinite (nifti1_io would turn it into 0 without a word).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include <zlib.h>

#include "ablate/error.hpp"
#include "ablate/regular_file.hpp"
#include "io_detail.hpp"

namespace ablate::io::detail {
namespace fs = std::filesystem;

namespace {

// Header fields as doubles, whatever their stored width and byte order.
struct NiftiReader {
  const std::vector<unsigned char>& head;
  bool swap;
  [[nodiscard]] std::uint64_t u(std::size_t off, std::size_t n) const {
    std::uint64_t v = 0;
    for (std::size_t b = 0; b < n; ++b) {
      v |= std::uint64_t(head[swap ? off + n - 1 - b : off + b]) << (8 * b);
    }
    return v;
  }
  [[nodiscard]] std::int64_t s(std::size_t off, std::size_t n) const {
    const std::uint64_t v = u(off, n);
    const std::uint64_t sign = std::uint64_t(1) << (8 * n - 1);
    return n == 8 ? std::int64_t(v) : std::int64_t(v ^ sign) - std::int64_t(sign);
  }
  [[nodiscard]] double f(std::size_t off, bool wide) const {
    if (wide) {
      double d = 0.0;
      const std::uint64_t bits = u(off, 8);
      std::memcpy(&d, &bits, 8);
      return d;
    }
    float x = 0.0F;
    const auto bits = std::uint32_t(u(off, 4));
    std::memcpy(&x, &bits, 4);
    return double(x);
  }
};

// Offsets of the NIfTI-1 (348-byte) and NIfTI-2 (540-byte) header fields used here.
struct NiftiLayout {
  std::size_t dim, dimWidth, datatype, bitpix, pixdim, voxOffset, qformCode, sformCode, quatern, srow;
  bool wide;  // doubles (NIfTI-2) or floats (NIfTI-1)
};
constexpr NiftiLayout kNifti1{40, 2, 70, 72, 76, 108, 252, 254, 256, 280, false};
constexpr NiftiLayout kNifti2{16, 8, 12, 14, 104, 168, 344, 348, 352, 400, true};

void checkNiftiGeometry(const NiftiReader& r, const NiftiLayout& l, std::size_t dims,
                        const std::string& where) {
  const std::size_t w = l.wide ? 8 : 4;
  std::vector<double> pixdim;
  for (std::size_t d = 0; d <= std::min<std::size_t>(dims, 3); ++d) {
    pixdim.push_back(r.f(l.pixdim + w * d, l.wide));
  }
  requireFinite(pixdim, where, "pixdim");
  const std::int64_t qform = r.s(l.qformCode, l.wide ? 4 : 2);
  const std::int64_t sform = r.s(l.sformCode, l.wide ? 4 : 2);
  if (qform > 0) {
    std::vector<double> q;
    for (std::size_t i = 0; i < 6; ++i) {
      q.push_back(r.f(l.quatern + w * i, l.wide));
    }
    requireFinite(q, where, "qform (quatern_b/c/d, qoffset_x/y/z)");
  }
  if (sform > 0) {
    std::array<double, 9> m{};
    std::vector<double> all;
    for (std::size_t row = 0; row < 3; ++row) {
      for (std::size_t c = 0; c < 4; ++c) {
        const double v = r.f(l.srow + w * (4 * row + c), l.wide);
        all.push_back(v);
        if (c < 3) {
          m[3 * row + c] = v;
        }
      }
    }
    requireFinite(all, where, "sform (srow_x/y/z)");
    if (!invertible3(m)) {
      throw InputError(where, "sform (srow_x/y/z): expected an invertible 3x3 matrix");
    }
  }
}

}  // namespace

namespace {

// Finds the first non-finite float32/float64 voxel in a byte stream fed chunk by chunk:
// nifti1_io turns NaN and inf into 0 silently, the NRRD reader passes them on to be refused.
class NonFiniteScan {
 public:
  NonFiniteScan(std::uint64_t begin, std::uint64_t end, unsigned width, bool swap)
      : begin_(begin), end_(end), width_(width), swap_(swap) {}
  void feed(const unsigned char* p, std::size_t n, std::uint64_t pos) {
    if (width_ == 0 || found_) {
      return;
    }
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint64_t at = pos + i;
      if (at < begin_ || at >= end_) {
        continue;
      }
      part_[len_++] = p[i];
      if (len_ == width_) {
        len_ = 0;
        if (swap_) {
          std::reverse(part_.begin(), part_.begin() + width_);
        }
        double v = 0.0;
        if (width_ == 4) {
          float x = 0.0F;
          std::memcpy(&x, part_.data(), 4);
          v = double(x);
        } else {
          std::memcpy(&v, part_.data(), 8);
        }
        if (!std::isfinite(v)) {
          found_ = true;
          index_ = (at + 1 - begin_) / width_ - 1;
          return;
        }
      }
    }
  }
  [[nodiscard]] bool found() const { return found_; }
  [[nodiscard]] std::uint64_t index() const { return index_; }

 private:
  std::uint64_t begin_, end_;
  unsigned width_;
  bool swap_;
  std::array<unsigned char, 8> part_{};
  unsigned len_ = 0;
  bool found_ = false;
  std::uint64_t index_ = 0;
};

// Reads up to `n` bytes into `out`; false on a gzip error.
bool gzFill(gzFile f, std::vector<unsigned char>& out, std::size_t n) {
  out.resize(n);
  std::size_t got = 0;
  while (got < n) {
    const int r = gzread(f, out.data() + got, unsigned(n - got));
    if (r < 0) {
      return false;
    }
    if (r == 0) {
      break;
    }
    got += std::size_t(r);
  }
  out.resize(got);
  return true;
}

}  // namespace

void checkNiftiFile(const fs::path& path) {
  const std::string where = path.string();
  requireRegularFile(path, "NIfTI image");
  std::unique_ptr<gzFile_s, int (*)(gzFile)> f(gzopen(where.c_str(), "rb"), gzclose);
  if (f == nullptr) {
    throw InputError(where, "cannot open");
  }
  auto gzFailed = [&] {
    int err = Z_OK;
    const char* msg = gzerror(f.get(), &err);
    return InputError(where, "cannot read NIfTI: corrupted or truncated gzip stream (" +
                                 std::string(msg == nullptr ? "" : msg) + ")");
  };
  std::vector<unsigned char> head;
  if (!gzFill(f.get(), head, 540)) {
    throw gzFailed();
  }
  if (head.size() < 348) {
    throw InputError(where, "cannot read NIfTI: file shorter than a NIfTI header");
  }
  const NiftiReader probe{head, false};
  const auto sz = probe.u(0, 4);
  const NiftiReader r{head, sz == 0x5C010000U || sz == 0x1C020000U};
  const auto hdr = r.u(0, 4);
  if (hdr != 348 && !(hdr == 540 && head.size() >= 540)) {
    throw InputError(where, "cannot read NIfTI: not a NIfTI-1 or NIfTI-2 header");
  }
  const NiftiLayout& l = hdr == 348 ? kNifti1 : kNifti2;
  const std::int64_t dims = r.s(l.dim, l.dimWidth);
  if (dims < 1 || dims > 7) {
    throw InputError(where, "cannot read NIfTI: dim[0] = " + std::to_string(dims) +
                                ", expected 1..7");
  }
  std::uint64_t voxels = 1;
  for (std::size_t d = 1; d <= std::size_t(dims); ++d) {
    const std::int64_t n = r.s(l.dim + l.dimWidth * d, l.dimWidth);
    if (n < 0 || n > kPolicy.maxDimension) {
      throw InputError(where, "cannot read NIfTI: dim[" + std::to_string(d) +
                                  "] = " + std::to_string(n) + ", expected 0.." +
                                  std::to_string(kPolicy.maxDimension));
    }
    voxels *= std::max<std::uint64_t>(1, std::uint64_t(n));
  }
  checkNiftiGeometry(r, l, std::size_t(dims), where);
  const std::uint64_t bitpix = r.u(l.bitpix, 2);
  const double off = l.wide ? double(r.s(l.voxOffset, 8)) : r.f(l.voxOffset, false);
  if (!std::isfinite(off) || off < 0.0 || off > 0x1p62) {
    throw InputError(where, "cannot read NIfTI: vox_offset " + std::to_string(off) +
                                " is not a byte offset");
  }
  const std::uint64_t voxOffset = std::uint64_t(std::max(hdr == 348 ? 352.0 : 544.0, off));
  const std::uint64_t need = voxOffset + voxels * (bitpix / 8);
  const std::uint64_t datatype = r.u(l.datatype, 2);  // 16: float32, 64: float64
  NonFiniteScan scan(voxOffset, need, datatype == 16 ? 4 : datatype == 64 ? 8 : 0, r.swap);
  scan.feed(head.data(), head.size(), 0);
  std::uint64_t total = head.size();
  std::vector<unsigned char> buf;
  do {
    if (!gzFill(f.get(), buf, 1U << 16)) {
      throw gzFailed();
    }
    scan.feed(buf.data(), buf.size(), total);
    total += buf.size();
  } while (!buf.empty());
  if (total < need) {
    throw InputError(where, "cannot read NIfTI: truncated, " + std::to_string(total) +
                                " bytes of " + std::to_string(need) + " expected");
  }
  if (scan.found()) {
    throw InputError(where, "image contains a non-finite value (voxel " +
                                std::to_string(scan.index()) + " is NaN or infinite)");
  }
}

}  // namespace ablate::io::detail
