// load(): dispatch between NIfTI and DICOM, series and time point selection.
#include "vobj/io/load.h"

#include <algorithm>
#include <cctype>
#include <set>

#include "vobj/core/error.h"
#include "vobj/io/dicom.h"
#include "vobj/io/dicom_seg.h"
#if __has_include("vobj/io/nifti.h")
#include "vobj/io/nifti.h"
#define VOBJ_IO_HAVE_NIFTI 1
#endif

namespace vobj::io {

bool isNiftiPath(const std::filesystem::path& path) {
  std::string name = path.filename().string();
  std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  auto ends = [&](const std::string& s) {
    return name.size() >= s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0;
  };
  return ends(".nii") || ends(".nii.gz") || ends(".hdr");
}

namespace {
std::int64_t voxelsOf(const DicomSeries& s) {
  std::int64_t n = 0;
  for (const auto& v : s.volumes) n += std::int64_t(v.dims.x) * v.dims.y * v.dims.z;
  return n;
}
std::string listing(const std::vector<const DicomSeries*>& series) {
  std::string out;
  for (const auto* s : series) {
    out += "\n  " + s->seriesUid + "  " + s->modality + "  '" + s->description + "'  " + std::to_string(s->volumes.size()) +
           " volume(s) of " + std::to_string(s->volumes.front().dims.x) + "x" + std::to_string(s->volumes.front().dims.y) +
           "x" + std::to_string(s->volumes.front().dims.z);
  }
  return out;
}
// "axial", "coronal", "sagittal" or "oblique" from the slice direction of a plan.
std::string planeOf(const DicomVolumePlan& v) {
  const dvec3 n = glm::normalize(glm::cross(dvec3(v.worldFromVoxel[0]), dvec3(v.worldFromVoxel[1])));
  const dvec3 a = glm::abs(n);
  if (a.z > 0.9) return "axial";
  if (a.y > 0.9) return "coronal";
  if (a.x > 0.9) return "sagittal";
  return "oblique";
}
// How the stacks of one series differ: "stack 0: 30 slices of 64x64 axial, stack 1: ...".
std::string describeStacks(const std::vector<const DicomSeries*>& stacks) {
  std::string out;
  for (const auto* s : stacks) {
    const auto& v = s->volumes.front();
    out += std::string(out.empty() ? "" : "; ") + "stack " + std::to_string(s->stack) + ": " + std::to_string(v.dims.z) +
           " slice(s) of " + std::to_string(v.dims.x) + "x" + std::to_string(v.dims.y) + " " + planeOf(v) +
           (s->volumes.size() > 1 ? " x " + std::to_string(s->volumes.size()) + " volumes" : "");
  }
  return out;
}
}  // namespace

namespace {
std::vector<Volume> loadPath(const std::filesystem::path& path, const LoadRequest& request);
}  // namespace

std::vector<Volume> load(const std::filesystem::path& path, const LoadRequest& request) {
  try {
    return loadPath(path, request);
  } catch (const std::bad_alloc&) {
    throw IoError("not enough memory to load it", ErrorContext{path.string()});
  }
}

namespace {
std::vector<Volume> loadPath(const std::filesystem::path& path, const LoadRequest& request) {
  const ErrorContext where{path.string(), "", ""};
  if (!std::filesystem::exists(path)) throw IoError("no such file or folder", where);
  if (isNiftiPath(path) && std::filesystem::is_regular_file(path)) {
#ifdef VOBJ_IO_HAVE_NIFTI
    if (request.timeIndex) {  // only that time point's voxels are read
      std::vector<Volume> one;
      one.push_back(readNifti(path, *request.timeIndex));
      return one;
    }
    return readNifti(path);
#else
    throw IoError("NIfTI reader not built", where);
#endif
  }

  if (isDicomSegFile(path)) {
    // A segmentation is a label volume of another series: read onto that series' grid, never as
    // an image of its own (its frames are segments, not slices).
    if (request.timeIndex && *request.timeIndex != 0)
      throw ArgumentError(
          "time index " + std::to_string(*request.timeIndex) + " outside [0, 1) (a DICOM SEG)", where);
    std::vector<Volume> one;
    one.push_back(std::move(readDicomSeg(path).labels));
    return one;
  }

  DicomScan scan = scanDicom({path});
  std::vector<DicomSeries> series = groupDicom(scan, DicomGroupOptions{request.allowAmbiguous});
  for (const auto& [uid, p] : scan.ambiguous)
    if (request.seriesUid.empty() || uid == request.seriesUid) throw DicomError(p.message, ErrorContext{p.path, p.tag, ""});
  if (series.empty()) {
    std::string why = scan.problems.empty() ? "no files" : "";
    for (std::size_t i = 0; i < scan.problems.size() && i < 3; ++i) {
      const auto& p = scan.problems[i];
      why += (i ? "; " : "") + p.path + ": " + (p.tag.empty() ? "" : p.tag + ": ") + p.message;
    }
    if (scan.problems.size() > 3) why += "; and " + std::to_string(scan.problems.size() - 3) + " more";
    if (scan.problems.size() == 1 && scan.problems.front().path == path.string())
      throw DicomError(scan.problems.front().message, ErrorContext{path.string(), scan.problems.front().tag, ""});
    throw DicomError("no loadable DICOM image (" + why + ")", where);
  }

  // Candidates: every series, or those matching the requested UID (a dynamic series matches by any
  // of its member series). Stacks of one series (a localizer beside the axial stack) share a UID;
  // request.stack picks one, else the largest is the series' volume.
  std::vector<const DicomSeries*> matches;
  for (const auto& s : series) {
    if (request.seriesUid.empty() || s.seriesUid == request.seriesUid ||
        std::find(s.memberSeriesUids.begin(), s.memberSeriesUids.end(), request.seriesUid) != s.memberSeriesUids.end())
      matches.push_back(&s);
  }
  std::vector<const DicomSeries*> all;
  for (const auto& s : series) all.push_back(&s);
  if (matches.empty()) throw IoError("no series " + request.seriesUid + "; found:" + listing(all), where);
  std::set<std::string> uids;
  for (const auto* s : matches) uids.insert(s->seriesUid);
  if (uids.size() > 1)
    throw IoError(std::to_string(uids.size()) + " series found; choose one by SeriesInstanceUID:" + listing(matches), where);
  std::sort(matches.begin(), matches.end(), [](const DicomSeries* a, const DicomSeries* b) { return a->stack < b->stack; });
  const DicomSeries* chosen = *std::max_element(matches.begin(), matches.end(), [](const DicomSeries* a, const DicomSeries* b) {
    return voxelsOf(*a) < voxelsOf(*b);
  });
  if (request.stack) {
    const auto it = std::find_if(matches.begin(), matches.end(), [&](const DicomSeries* s) { return s->stack == *request.stack; });
    if (it == matches.end())
      throw ArgumentError("stack " + std::to_string(*request.stack) + " outside [0, " + std::to_string(matches.size()) +
                              ") (" + describeStacks(matches) + ")",
                          where);
    chosen = *it;
  }

  std::vector<const DicomVolumePlan*> plans;
  if (request.timeIndex) {
    if (*request.timeIndex < 0 || *request.timeIndex >= int(chosen->volumes.size()))
      throw ArgumentError("time index " + std::to_string(*request.timeIndex) + " outside [0, " +
                              std::to_string(chosen->volumes.size()) + ")",
                          where);
    plans.push_back(&chosen->volumes[std::size_t(*request.timeIndex)]);
  } else {
    for (const auto& v : chosen->volumes) plans.push_back(&v);
  }
  std::vector<Volume> out;
  for (const auto* p : plans) {
    out.push_back(loadPlan(scan, *p));
    if (matches.size() > 1)
      out.back().metadata.warnings.push_back("series holds " + std::to_string(matches.size()) + " stacks (" +
                                             describeStacks(matches) + "): stack " + std::to_string(chosen->stack) +
                                             " loaded, choose another with --stack");
  }
  return out;
}
}  // namespace

Volume loadLabels(const std::filesystem::path& path, const Volume& grid) {
  if (isDicomSegFile(path)) return std::move(readDicomSeg(path, grid).labels);
  return loadOne(path);
}

}  // namespace vobj::io
