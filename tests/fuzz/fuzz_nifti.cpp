// NIfTI-1 and NIfTI-2 files: the first input byte picks .nii, .nii.gz (the rest gzip-compressed
// here, so the fuzzer mutates the header and voxels, not the deflate stream) or a .hdr/.img pair
// (split after the header). Oracle: a typed error, or volumes with the header's grid, a finite
// invertible worldFromVoxel, and, for small ones, a write and re-read that gives the same voxels.
#include <zlib.h>

#include <cmath>
#include <cstring>

#include "fuzz_support.h"
#include "vobj/core/error.h"
#include "vobj/io/nifti.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const int mode = data[0] % 3;
  const std::uint8_t* body = data + 1;
  const std::size_t n = size - 1;
  namespace fs = std::filesystem;
  fs::path path;
  if (mode == 0) {
    path = vobj::fuzz::writeScratch("in.nii", body, n);
  } else if (mode == 1) {
    path = vobj::fuzz::scratchDir() / "in.nii.gz";
    gzFile gz = gzopen(path.c_str(), "wb1");
    if (!gz) return 0;
    if (n > 0) gzwrite(gz, body, unsigned(n));
    gzclose(gz);
  } else {
    // NIfTI-2 headers are 540 bytes (sizeof_hdr 540 in the first 4), NIfTI-1 ones 348.
    std::int32_t sizeofHdr = 0;
    if (n >= 4) std::memcpy(&sizeofHdr, body, 4);
    const std::size_t cut = std::min(n, std::size_t(sizeofHdr == 540 ? 544 : 352));
    path = vobj::fuzz::writeScratch("in.hdr", body, cut);
    vobj::fuzz::writeScratch("in.img", body + cut, n - cut);
  }
  std::vector<vobj::Volume> volumes;
  try {
    volumes = vobj::io::readNifti(path);
  } catch (const vobj::Error&) {
    return 0;
  }
  VOBJ_FUZZ_CHECK(!volumes.empty(), "a file that loads has a volume");
  std::size_t voxels = 0;
  for (const vobj::Volume& v : volumes) {
    VOBJ_FUZZ_CHECK(v.dims() == volumes.front().dims(), "time points share the grid");
    const auto& m = v.worldFromVoxel();
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) VOBJ_FUZZ_CHECK(std::isfinite(m[c][r]), "finite worldFromVoxel");
    VOBJ_FUZZ_CHECK(glm::determinant(glm::dmat3(m)) != 0.0, "invertible worldFromVoxel");
    voxels += std::size_t(v.voxelCount());
  }
  if (voxels > 4096) return 0;
  const fs::path again = vobj::fuzz::scratchDir() / "again.nii";
  try {
    vobj::io::writeNifti(volumes, again);
  } catch (const vobj::Error&) {
    return 0;  // some loadable files cannot be written (NIfTI-1 limits): not the reader's business
  }
  const std::vector<vobj::Volume> back = vobj::io::readNifti(again);
  VOBJ_FUZZ_CHECK(back.size() == volumes.size(), "re-read has every time point");
  for (std::size_t t = 0; t < back.size(); ++t) {
    VOBJ_FUZZ_CHECK(back[t].dims() == volumes[t].dims() && back[t].type() == volumes[t].type(), "re-read grid");
    if (volumes[t].type() == vobj::VoxelType::Float32) {
      // As values: a zero may come back with the other sign, a NaN with another payload.
      const std::span<const float> a = volumes[t].voxels<float>(), b = back[t].voxels<float>();
      for (std::size_t i = 0; i < a.size(); ++i)
        VOBJ_FUZZ_CHECK(a[i] == b[i] || (std::isnan(a[i]) && std::isnan(b[i])), "re-read voxels");
    } else {
      const std::span<const std::byte> a = volumes[t].rawBytes(), b = back[t].rawBytes();
      VOBJ_FUZZ_CHECK(a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size()) == 0, "re-read voxels");
    }
  }
  return 0;
}
