// groupDicom(): studies -> series -> stacks -> time points -> volume plans with geometry checks.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>
#include <set>
#include <tuple>

#include "vobj/core/error.h"
#include "vobj/io/dicom.h"
#include "vobj/io/suv.h"

namespace vobj::io {

namespace {

// Two slice positions closer than this along the normal are the same position (DS values carry
// about 6 significant digits; real slices are >= 0.1 mm apart).
constexpr double kSamePositionMm = 0.01;
// Orientation components equal within this belong to one stack.
constexpr double kSameOrientation = 1e-3;
// Spacing is uniform when every step is within max(1 % of the median step, 0.01 mm) of the median.
constexpr double kSpacingRelTol = 0.01;
constexpr double kSpacingAbsTolMm = 0.01;
// A step this many times the median is reported as missing slices.
constexpr double kMissingSliceRatio = 1.5;

std::string fmt(const char* f, double a) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, a);
  return buf;
}

struct FrameRef {
  int file, frame;
  double d = 0.0;  // position along the stack normal
};

const DicomFrame& frameOf(const DicomScan& s, const FrameRef& r) {
  return s.files[std::size_t(r.file)].frames[std::size_t(r.frame)];
}

bool sameOrientation(const std::array<double, 6>& a, const std::array<double, 6>& b) {
  for (int i = 0; i < 6; ++i)
    if (std::abs(a[std::size_t(i)] - b[std::size_t(i)]) > kSameOrientation) return false;
  return true;
}

struct Stack {
  int rows = 0, columns = 0;
  std::optional<std::array<double, 6>> orientation;
  std::vector<FrameRef> frames;
};

void addUnique(std::vector<std::string>& v, const std::string& s) {
  if (std::find(v.begin(), v.end(), s) == v.end()) v.push_back(s);
}

// RescaleType "US" means unspecified (PS3.3 C.11.1.1.2), not a unit: such values are unlabelled,
// and a CT so labelled is not in Hounsfield units. A CT without RescaleType is HU (CT Image IOD).
std::string valueUnitOf(const DicomFile& f) {
  if (f.modality == "PT") return f.pet.units;
  if (f.rescaleType == "US") return "";
  if (!f.rescaleType.empty()) return f.rescaleType;
  if (f.modality == "CT") return "HU";
  return "";
}

// The slice vector of a stack of two or more slices sorted along the normal (per output slice,
// with an in-plane part for a gantry tilt), its output slice count and, when the positions are not
// evenly spaced, where each output slice is interpolated (plan.resampleAt); warnings say what was
// found.
dvec3 stackSliceVector(const DicomScan& scan, const std::vector<FrameRef>& frames, const dvec3& origin,
                       const std::array<double, 2>& ps, int& outSlices, DicomVolumePlan& plan,
                       std::vector<std::string>& warnings) {
  const int ns = int(frames.size());
  const double extent = frames.back().d - frames.front().d;
  const dvec3 pLast = *frameOf(scan, frames.back()).position;
  // Per mm along the normal; has an in-plane part for a gantry-tilted (sheared) stack.
  const dvec3 v = (pLast - origin) / extent;
  const double tiltDeg = std::acos(std::clamp(1.0 / glm::length(v), -1.0, 1.0)) * 180.0 / M_PI;
  if (tiltDeg > 0.05)
    warnings.push_back("gantry tilt " + fmt("%.2f", tiltDeg) +
                       " degrees: slices are sheared, kept as a sheared worldFromVoxel (not resampled)");
  double maxOff = 0.0;
  for (const auto& fr : frames) {
    const dvec3 p = *frameOf(scan, fr).position;
    maxOff = std::max(maxOff, glm::length(p - (origin + v * (fr.d - frames.front().d))));
  }
  if (maxOff > std::max(kSamePositionMm, 0.05 * std::min(ps[0], ps[1])))
    warnings.push_back("slice positions do not lie on a line (up to " + fmt("%.3f", maxOff) + " mm off)");

  std::vector<double> steps;
  for (int k = 0; k + 1 < ns; ++k) steps.push_back(frames[std::size_t(k + 1)].d - frames[std::size_t(k)].d);
  std::vector<double> sorted = steps;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double med = sorted[sorted.size() / 2];
  const double tol = std::max(kSpacingRelTol * med, kSpacingAbsTolMm);
  const auto [mn, mx] = std::minmax_element(steps.begin(), steps.end());
  bool uniform = true;
  int gaps = 0;
  for (double s : steps) {
    if (std::abs(s - med) > tol) uniform = false;
    if (s > kMissingSliceRatio * med) ++gaps;
  }
  if (gaps)
    warnings.push_back(std::to_string(gaps) + " gap(s) larger than " + fmt("%.1f", kMissingSliceRatio) +
                       " x the median slice step " + fmt("%.3f", med) + " mm: missing slices");
  double step = extent / (ns - 1);
  if (!uniform) {
    // At most 4 x the source slices + 64: positions far apart (two stacks in one series, a stray
    // position) would otherwise ask for millions of slices at the median step. A capped grid is
    // coarser than the median step, never misplaced.
    const int cap = 4 * ns + 64;
    const double want = med > 0.0 ? std::round(extent / med) + 1.0 : double(cap);
    outSlices = int(std::clamp(want, 2.0, double(cap)));
    if (want > cap)
      warnings.push_back("slices span " + fmt("%.1f", extent) + " mm, " + fmt("%.0f", want) +
                         " median steps: resampled onto " + std::to_string(cap) + " slices only");
    step = extent / (outSlices - 1);
    warnings.push_back("slice spacing not uniform (steps " + fmt("%.3f", *mn) + " to " + fmt("%.3f", *mx) +
                       " mm, tolerance max(1 % of median, 0.01 mm)): resampled by linear interpolation onto " +
                       std::to_string(outSlices) + " slices " + fmt("%.3f", step) + " mm apart");
    std::size_t j = 0;
    for (int k = 0; k < outSlices; ++k) {
      const double d = frames.front().d + k * step;
      while (j + 2 < frames.size() && frames[j + 1].d <= d) ++j;
      const double t = std::clamp((d - frames[j].d) / (frames[j + 1].d - frames[j].d), 0.0, 1.0);
      plan.resampleAt.push_back(double(j) + t);
    }
  }
  return v * step;
}

// What a volume says of itself, from its first file and frame; the warnings of its files and one
// for pixel padding join the plan's.
VolumeMetadata planMetadata(const DicomScan& scan, const std::vector<FrameRef>& frames,
                            std::vector<std::string>& warnings) {
  const DicomFile& first = scan.files[std::size_t(frames.front().file)];
  const DicomFrame& f0 = frameOf(scan, frames.front());
  VolumeMetadata md;
  md.modality = first.modality;
  md.frameOfReferenceUid = first.frameOfReferenceUid;
  md.studyInstanceUid = first.studyUid;
  md.seriesInstanceUid = first.seriesUid;
  md.seriesDescription = first.seriesDescription;
  md.valueUnit = valueUnitOf(first);
  md.monochrome1 = first.photometric == "MONOCHROME1";
  md.echoTimeMs = f0.echoTimeMs;
  md.repetitionTimeMs = first.repetitionTimeMs;
  md.bValue = f0.bValue;
  md.diffusionGradient = f0.gradient;
  md.frameType = f0.frameType;
  md.manufacturer = first.manufacturer;
  md.seriesNumber = first.seriesNumber;
  {
    std::set<int> files;
    for (const auto& fr : frames) files.insert(fr.file);
    md.sourcePath = files.size() == 1 ? first.path.string() : first.path.parent_path().string();
    for (int fi : files)
      for (const auto& w : scan.files[std::size_t(fi)].warnings) addUnique(warnings, w);
  }
  // Padding: one warning per volume, in the first slice's physical units.
  if (first.pixelPaddingValue) {
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "(0028,0120) PixelPaddingValue %g (stored; %g physical): voxels outside the field of view hold it",
                  *first.pixelPaddingValue, *first.pixelPaddingValue * f0.rescaleSlope + f0.rescaleIntercept);
    addUnique(warnings, buf);
  }
  return md;
}

// Builds a plan from one time point's frames, sorted along the normal, one frame per position.
DicomVolumePlan buildPlan(const DicomScan& scan, std::vector<FrameRef> frames, std::vector<std::string> warnings) {
  DicomVolumePlan plan;
  const DicomFile& first = scan.files[std::size_t(frames.front().file)];
  const DicomFrame& f0 = frameOf(scan, frames.front());
  std::sort(frames.begin(), frames.end(), [](const FrameRef& a, const FrameRef& b) { return a.d < b.d; });

  dvec3 r(1, 0, 0), c(0, 1, 0);
  if (f0.orientation) {
    const auto& o = *f0.orientation;
    r = glm::normalize(dvec3(o[0], o[1], o[2]));
    c = glm::normalize(dvec3(o[3], o[4], o[5]));
  } else {
    warnings.push_back("no (0020,0037) ImageOrientationPatient: identity orientation assumed");
  }
  const dvec3 n = glm::normalize(glm::cross(r, c));
  std::array<double, 2> ps{1.0, 1.0};
  if (f0.pixelSpacing) ps = *f0.pixelSpacing;
  else warnings.push_back("no (0028,0030) PixelSpacing: 1 mm assumed");
  for (const auto& fr : frames) {
    const auto& sp = frameOf(scan, fr).pixelSpacing;
    if (sp && (std::abs((*sp)[0] - ps[0]) > 1e-4 * ps[0] || std::abs((*sp)[1] - ps[1]) > 1e-4 * ps[1])) {
      addUnique(warnings, "(0028,0030) PixelSpacing differs between slices: the first slice's is used");
      break;
    }
  }
  dvec3 origin(0.0);
  if (f0.position) origin = *frameOf(scan, frames.front()).position;
  else warnings.push_back("no (0020,0032) ImagePositionPatient: origin at 0 assumed");

  const int ns = int(frames.size());
  // A single slice is as thick as its SliceThickness (1 mm when absent or unusable).
  double thickness = frameOf(scan, frames.front()).sliceThickness.value_or(1.0);
  if (!std::isfinite(thickness) || !(thickness > 0.0)) thickness = 1.0;
  dvec3 sliceVec = n * thickness;
  int outSlices = ns;
  if (ns > 1) sliceVec = stackSliceVector(scan, frames, origin, ps, outSlices, plan, warnings);

  dmat4 m(1.0);
  m[0] = dvec4(r * ps[1], 0.0);  // i runs along a row: column spacing
  m[1] = dvec4(c * ps[0], 0.0);  // j runs down the columns: row spacing
  m[2] = dvec4(sliceVec, 0.0);
  m[3] = dvec4(origin, 1.0);
  plan.worldFromVoxel = m;
  plan.dims = glm::ivec3(first.columns, first.rows, outSlices);
  for (const auto& fr : frames) {
    const DicomFrame& f = frameOf(scan, fr);
    plan.slices.push_back({fr.file, fr.frame, f.rescaleSlope, f.rescaleIntercept, fr.d});
  }

  plan.metadata = planMetadata(scan, frames, warnings);
  VolumeMetadata& md = plan.metadata;
  for (const auto& w : warnings) addUnique(md.warnings, w);
  return plan;
}

// A frame's value of one volume key: numbers compared in order, then text.
struct KeyValue {
  std::vector<double> nums;
  std::string text;
  auto operator<=>(const KeyValue&) const = default;
};

// Keys that tell volumes at one slice position apart, in order of preference (docs/dicom.md).
// Rank: a volume is the k-th frame at every position in the key's order (times that differ from
// slice to slice). Value: the volumes are the key's distinct values, in value order (indices,
// echo numbers). Acquired: distinct values in acquisition order (the lowest InstanceNumber of each
// volume), as b-values and image types have no order of their own.
enum class KeyOrder { Rank, Value, Acquired };
struct VolumeKey {
  const char* name;
  const char* meaning;
  KeyOrder order;
  std::optional<KeyValue> (*get)(const DicomFile&, const DicomFrame&);
};
std::optional<KeyValue> number(std::optional<double> v) { return v ? std::optional<KeyValue>(KeyValue{{*v}, ""}) : std::nullopt; }
const VolumeKey kVolumeKeys[] = {
    {"DimensionIndexValues", "index", KeyOrder::Value,
     [](const DicomFile& f, const DicomFrame& fr) {
       if (!f.enhanced || fr.dimensionIndex.empty()) return std::optional<KeyValue>();
       return std::optional<KeyValue>(KeyValue{std::vector<double>(fr.dimensionIndex.begin(), fr.dimensionIndex.end()), ""});
     }},
    {"TemporalPositionIdentifier", "time", KeyOrder::Value,
     [](const DicomFile&, const DicomFrame& fr) {
       return number(fr.temporalPosition ? std::optional<double>(*fr.temporalPosition) : std::nullopt);
     }},
    {"TriggerTime", "phase", KeyOrder::Rank, [](const DicomFile&, const DicomFrame& fr) { return number(fr.triggerTimeMs); }},
    {"NominalPercentageOfCardiacPhase", "phase", KeyOrder::Value,
     [](const DicomFile&, const DicomFrame& fr) { return number(fr.cardiacPhasePercent); }},
    {"AcquisitionTime", "time", KeyOrder::Rank, [](const DicomFile&, const DicomFrame& fr) { return number(fr.acquisitionTimeS); }},
    {"ContentTime", "time", KeyOrder::Rank, [](const DicomFile&, const DicomFrame& fr) { return number(fr.contentTimeS); }},
    // InstanceNumber orders volumes only where the series says it holds several time points.
    {"InstanceNumber", "time", KeyOrder::Rank,
     [](const DicomFile& f, const DicomFrame& fr) {
       if (!f.numberOfTemporalPositions || *f.numberOfTemporalPositions < 2 || !fr.instanceNumber)
         return std::optional<KeyValue>();
       return number(double(*fr.instanceNumber));
     }},
    {"EchoNumbers", "echo", KeyOrder::Value,
     [](const DicomFile&, const DicomFrame& fr) {
       return number(fr.echoNumber ? std::optional<double>(*fr.echoNumber) : std::nullopt);
     }},
    {"DiffusionBValue", "b-value", KeyOrder::Acquired,
     [](const DicomFile&, const DicomFrame& fr) {
       if (!fr.bValue) return std::optional<KeyValue>();
       KeyValue v{{*fr.bValue}, ""};
       if (fr.gradient) v.nums.insert(v.nums.end(), {fr.gradient->x, fr.gradient->y, fr.gradient->z});
       return std::optional<KeyValue>(v);
     }},
    {"FrameType", "frame type", KeyOrder::Acquired,
     [](const DicomFile&, const DicomFrame& fr) {
       return fr.frameType.empty() ? std::optional<KeyValue>() : std::optional<KeyValue>(KeyValue{{}, fr.frameType});
     }},
};

// The first key that gives every frame a value, distinct at each position; nullptr when none does.
const VolumeKey* separatingKey(const DicomScan& scan, const std::vector<std::vector<FrameRef>>& positions) {
  for (const auto& k : kVolumeKeys) {
    bool ok = true;
    for (const auto& p : positions) {
      std::set<KeyValue> values;
      for (const auto& fr : p) {
        const auto v = k.get(scan.files[std::size_t(fr.file)], frameOf(scan, fr));
        if (!v || !values.insert(*v).second) {
          ok = false;
          break;
        }
      }
      if (!ok) break;
    }
    if (ok) return &k;
  }
  return nullptr;
}

// A frame order that never depends on file names: InstanceNumber, SOPInstanceUID, frame number.
bool beforeInFile(const DicomScan& scan, const FrameRef& a, const FrameRef& b) {
  const DicomFile &fa = scan.files[std::size_t(a.file)], &fb = scan.files[std::size_t(b.file)];
  const int ia = frameOf(scan, a).instanceNumber.value_or(0), ib = frameOf(scan, b).instanceNumber.value_or(0);
  return std::tie(ia, fa.sopInstanceUid, a.frame) < std::tie(ib, fb.sopInstanceUid, b.frame);
}

// Repeated positions no key tells apart: a problem naming two files, or with allowAmbiguous one
// frame per position (the first by beforeInFile) and a warning that names the choice.
bool resolveAmbiguous(DicomScan& scan, std::vector<std::vector<FrameRef>>& positions, bool allow,
                      std::vector<std::string>& warnings) {
  std::size_t dup = 0;
  const std::vector<FrameRef>* example = nullptr;
  for (auto& p : positions) {
    std::sort(p.begin(), p.end(), [&](const FrameRef& a, const FrameRef& b) { return beforeInFile(scan, a, b); });
    if (p.size() > 1 && !example) example = &p;
    dup += p.size() - 1;
  }
  const DicomFile& a = scan.files[std::size_t((*example)[0].file)];
  const DicomFile& b = scan.files[std::size_t((*example)[1].file)];
  const std::string where = fmt("%.3f", (*example)[0].d) + " mm along the slice normal";
  if (!allow) {
    scan.problems.push_back({a.path.string(), "(0020,0032) ImagePositionPatient",
                             "same slice position as " + b.path.string() + " (" + where +
                                 ") and no key tells their volumes apart (TemporalPositionIdentifier, TriggerTime, "
                                 "AcquisitionTime, ContentTime, InstanceNumber with NumberOfTemporalPositions, "
                                 "EchoNumbers, b-value, FrameType all fail): series not loaded; --allow-ambiguous "
                                 "keeps one frame per position"});
    scan.ambiguous.emplace(a.seriesUid, scan.problems.back());
    return false;
  }
  warnings.push_back(std::to_string(dup) +
                     " repeated slice position(s) with no key to tell their volumes apart (--allow-ambiguous): the "
                     "frame with the lowest InstanceNumber was kept at each, e.g. " +
                     a.path.string() + " over " + b.path.string() + " at " + where);
  for (auto& p : positions) p.resize(1);
  return true;
}

// Frames of each volume in the key's order: by distinct value, or by rank at each position.
std::vector<std::vector<FrameRef>> splitByKey(const DicomScan& scan, std::vector<std::vector<FrameRef>>& positions,
                                              const VolumeKey& key) {
  auto value = [&](const FrameRef& fr) { return *key.get(scan.files[std::size_t(fr.file)], frameOf(scan, fr)); };
  std::vector<std::vector<FrameRef>> volumes;
  if (key.order != KeyOrder::Rank) {
    std::map<KeyValue, std::vector<FrameRef>> byValue;
    for (const auto& p : positions)
      for (const auto& fr : p) byValue[value(fr)].push_back(fr);
    for (auto& [v, frames] : byValue) volumes.push_back(std::move(frames));
    if (key.order == KeyOrder::Acquired) {
      auto firstOf = [&](const std::vector<FrameRef>& frames) {
        return *std::min_element(frames.begin(), frames.end(),
                                 [&](const FrameRef& a, const FrameRef& b) { return beforeInFile(scan, a, b); });
      };
      std::stable_sort(volumes.begin(), volumes.end(), [&](const auto& a, const auto& b) {
        return beforeInFile(scan, firstOf(a), firstOf(b));
      });
    }
    return volumes;
  }
  for (auto& p : positions) {
    std::sort(p.begin(), p.end(), [&](const FrameRef& a, const FrameRef& b) { return value(a) < value(b); });
    if (volumes.size() < p.size()) volumes.resize(p.size());
    for (std::size_t t = 0; t < p.size(); ++t) volumes[t].push_back(p[t]);
  }
  return volumes;
}

std::optional<double> meanOf(const DicomScan& scan, const std::vector<FrameRef>& frames,
                             std::optional<double> (*get)(const DicomFrame&)) {
  double sum = 0.0;
  for (const auto& fr : frames) {
    const auto v = get(frameOf(scan, fr));
    if (!v) return std::nullopt;
    sum += *v;
  }
  return frames.empty() ? std::nullopt : std::optional<double>(sum / double(frames.size()));
}
std::optional<double> earliest(const DicomScan& scan, const std::vector<FrameRef>& frames,
                               std::optional<double> (*get)(const DicomFrame&)) {
  std::optional<double> best;
  for (const auto& fr : frames) {
    const auto v = get(frameOf(scan, fr));
    if (!v) return std::nullopt;
    if (!best || *v < *best) best = v;
  }
  return best;
}

// Time of each volume in ms: trigger times as they are; acquisition and content times from the
// first volume's earliest slice (so the first volume starts at exactly 0); InstanceNumber volumes
// one RepetitionTime apart.
std::vector<std::optional<double>> volumeTimesMs(const DicomScan& scan, const std::vector<std::vector<FrameRef>>& volumes,
                                                 const std::string& key) {
  std::vector<std::optional<double>> out(volumes.size());
  auto trigger = [](const DicomFrame& f) { return f.triggerTimeMs; };
  auto acquisition = [](const DicomFrame& f) { return f.acquisitionTimeS; };
  auto content = [](const DicomFrame& f) { return f.contentTimeS; };
  const DicomFile& first = scan.files[std::size_t(volumes.front().front().file)];
  for (std::size_t t = 0; t < volumes.size(); ++t) {
    if (key == "AcquisitionTime" || key == "ContentTime") {
      const auto get = key == "AcquisitionTime" ? +acquisition : +content;
      const auto t0 = earliest(scan, volumes.front(), get), tt = earliest(scan, volumes[t], get);
      if (t0 && tt) out[t] = (*tt - *t0) * 1000.0;
    } else if (key == "InstanceNumber") {
      if (first.repetitionTimeMs) out[t] = double(t) * *first.repetitionTimeMs;
    } else if (key != "EchoNumbers" && key != "DiffusionBValue" && key != "FrameType") {
      // TriggerTime, and labels of time or phase: the trigger time when every frame has one.
      out[t] = meanOf(scan, volumes[t], +trigger);
    }
  }
  return out;
}

struct StackPlans {
  std::vector<DicomVolumePlan> plans;
  std::string key, meaning;
};

// Splits one stack into volumes (each one frame per position) and builds their plans.
StackPlans planStack(DicomScan& scan, Stack& st, const DicomGroupOptions& options) {
  dvec3 n(0, 0, 1);
  if (st.orientation) {
    const auto& o = *st.orientation;
    n = glm::normalize(glm::cross(dvec3(o[0], o[1], o[2]), dvec3(o[3], o[4], o[5])));
  }
  for (auto& fr : st.frames) {
    const auto& p = frameOf(scan, fr).position;
    fr.d = p ? glm::dot(*p, n) : 0.0;
  }
  std::sort(st.frames.begin(), st.frames.end(), [&](const FrameRef& a, const FrameRef& b) {
    return a.d != b.d ? a.d < b.d : beforeInFile(scan, a, b);
  });
  std::vector<std::vector<FrameRef>> positions;
  for (const auto& fr : st.frames) {
    if (positions.empty() || fr.d - positions.back().front().d > kSamePositionMm) positions.emplace_back();
    positions.back().push_back(fr);
  }
  std::size_t most = 0, least = st.frames.size();
  for (const auto& p : positions) {
    most = std::max(most, p.size());
    least = std::min(least, p.size());
  }
  StackPlans out;
  std::vector<std::string> warnings;
  std::vector<std::vector<FrameRef>> volumes;
  std::vector<std::optional<double>> timeValueMs;
  const VolumeKey* key = most > 1 ? separatingKey(scan, positions) : nullptr;
  if (most == 1 || !key) {
    if (most > 1 && !resolveAmbiguous(scan, positions, options.allowAmbiguous, warnings)) return out;
    volumes.emplace_back();
    for (auto& p : positions) volumes.back().push_back(p.front());
    timeValueMs.push_back(std::nullopt);
  } else {
    volumes = splitByKey(scan, positions, *key);
    out.key = key->name;
    const DicomFile& f0 = scan.files[std::size_t(st.frames.front().file)];
    out.meaning = key->meaning;
    if (out.key == "DimensionIndexValues" && !f0.dimensionMeaning.empty()) out.meaning = f0.dimensionMeaning;
    // An ECG-gated series (CardiacNumberOfImages) counts phases; without it a trigger time is a time.
    if ((out.key == "TriggerTime" || out.key == "TemporalPositionIdentifier") && out.meaning != "index")
      out.meaning = f0.cardiacNumberOfImages ? "phase" : "time";
    timeValueMs = volumeTimesMs(scan, volumes, out.key);
    if (least != most)
      warnings.push_back("slice positions hold " + std::to_string(least) + " to " + std::to_string(most) +
                         " volumes: some volumes miss slices");
    warnings.push_back(std::to_string(volumes.size()) + " volumes (" + out.meaning + ") told apart by " + out.key);
    const auto& cni = f0.cardiacNumberOfImages;
    if (cni && *cni > 0 && std::size_t(*cni) != volumes.size() && out.meaning == "phase")
      warnings.push_back("(0018,1090) CardiacNumberOfImages is " + std::to_string(*cni) + " but " +
                         std::to_string(volumes.size()) + " time points were found");
  }
  for (std::size_t t = 0; t < volumes.size(); ++t) {
    auto plan = buildPlan(scan, volumes[t], warnings);
    plan.metadata.timeIndex = int(t);
    plan.metadata.timeCount = int(volumes.size());
    plan.metadata.timeValueMs = timeValueMs[t];
    plan.metadata.timeKey = out.key;
    plan.metadata.timeMeaning = out.meaning;
    out.plans.push_back(std::move(plan));
  }
  return out;
}

void applySuv(const DicomScan& scan, DicomSeries& s, const std::vector<int>& files) {
  if (s.modality != "PT") return;
  // Earliest acquisition of the series (QIBA: used when SeriesTime is later).
  std::string bestDate, bestTime;
  double best = 1e300;
  for (int fi : files) {
    const auto& p = scan.files[std::size_t(fi)].pet;
    const auto t = parseDicomTime(p.acquisitionTime);
    if (!t) continue;
    const auto d = parseDicomDate(p.acquisitionDate);
    const double v = (d ? double(*d) * 86400.0 : 0.0) + *t;
    if (v < best) {
      best = v;
      bestDate = p.acquisitionDate;
      bestTime = p.acquisitionTime;
    }
  }
  const SuvResult r = computeSuv(scan.files[std::size_t(files.front())].pet, bestDate, bestTime);
  for (auto& v : s.volumes) {
    v.metadata.suvFactor = r.factor;
    v.metadata.suvReason = r.factor ? "" : r.reason;
  }
}

bool sameGeometry(const DicomVolumePlan& a, const DicomVolumePlan& b) {
  if (a.dims != b.dims) return false;
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 3; ++r)
      if (std::abs(a.worldFromVoxel[c][r] - b.worldFromVoxel[c][r]) > 1e-3) return false;
  return true;
}

// Dynamic series: one series per time point (same study, frame of reference, description and
// geometry, distinct acquisition times) become one time series ordered by AcquisitionTime.
void mergeDynamic(const DicomScan& scan, std::vector<DicomSeries>& all) {
  auto acqTime = [&](const DicomSeries& s) -> std::optional<double> {
    std::optional<double> best;
    for (const auto& sl : s.volumes.front().slices) {
      const auto t = scan.files[std::size_t(sl.file)].frames[std::size_t(sl.frame)].acquisitionTimeS;
      if (t && (!best || *t < *best)) best = t;
    }
    return best;
  };
  std::vector<bool> used(all.size(), false);
  std::vector<DicomSeries> out;
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (used[i]) continue;
    used[i] = true;
    std::vector<std::size_t> group{i};
    const DicomSeries& a = all[i];
    if (a.volumes.size() == 1 && a.volumes.front().dims.z > 1 && acqTime(a)) {
      for (std::size_t j = i + 1; j < all.size(); ++j) {
        const DicomSeries& b = all[j];
        if (used[j] || b.volumes.size() != 1 || b.studyUid != a.studyUid || b.frameOfReferenceUid != a.frameOfReferenceUid ||
            b.modality != a.modality || b.description != a.description || b.seriesUid == a.seriesUid ||
            !sameGeometry(a.volumes.front(), b.volumes.front()) || !acqTime(b))
          continue;
        group.push_back(j);
      }
    }
    std::set<double> times;
    for (auto g : group) times.insert(*acqTime(all[g]));
    if (group.size() < 2 || times.size() != group.size()) {
      out.push_back(std::move(all[i]));
      for (std::size_t g = 1; g < group.size(); ++g) used[group[g]] = false;
      continue;
    }
    for (auto g : group) used[g] = true;
    DicomSeries merged = all[group.front()];
    merged.volumes.clear();
    merged.memberSeriesUids.clear();
    merged.volumeKey = "AcquisitionTime";
    merged.volumeMeaning = "time";
    // Times of day: a series spanning more than 12 h is taken to cross midnight.
    std::vector<double> when;
    for (auto g : group) when.push_back(*acqTime(all[g]));
    if (*std::max_element(when.begin(), when.end()) - *std::min_element(when.begin(), when.end()) > 43200.0)
      for (auto& w : when)
        if (w < 43200.0) w += 86400.0;
    {
      std::vector<std::size_t> idx(group.size());
      std::iota(idx.begin(), idx.end(), 0);
      std::sort(idx.begin(), idx.end(), [&](std::size_t x, std::size_t y) { return when[x] < when[y]; });
      std::vector<std::size_t> g2;
      std::vector<double> w2;
      for (auto i2 : idx) {
        g2.push_back(group[i2]);
        w2.push_back(when[i2]);
      }
      group = g2;
      when = w2;
    }
    const double t0 = when.front();
    for (std::size_t t = 0; t < group.size(); ++t) {
      DicomSeries& s = all[group[t]];
      merged.memberSeriesUids.push_back(s.seriesUid);
      DicomVolumePlan p = std::move(s.volumes.front());
      p.metadata.timeIndex = int(t);
      p.metadata.timeCount = int(group.size());
      p.metadata.timeValueMs = (when[t] - t0) * 1000.0;
      p.metadata.timeKey = "AcquisitionTime";
      p.metadata.timeMeaning = "time";
      p.metadata.warnings.push_back("time point " + std::to_string(t) + " of a dynamic series of " +
                                    std::to_string(group.size()) + " series ordered by AcquisitionTime");
      merged.volumes.push_back(std::move(p));
    }
    out.push_back(std::move(merged));
  }
  all = std::move(out);
}

}  // namespace

namespace {

// Frames of one series split by orientation and size, largest stack first, then by orientation and
// size (never by file order, so --stack K names the same stack whatever the file names).
std::vector<Stack> stacksOf(DicomScan& scan, const std::vector<int>& files) {
  int frameCount = 0;
  for (int fi : files) frameCount += int(scan.files[std::size_t(fi)].frames.size());
  std::vector<Stack> stacks;
  for (int fi : files) {
    const DicomFile& f = scan.files[std::size_t(fi)];
    for (int k = 0; k < int(f.frames.size()); ++k) {
      const DicomFrame& fr = f.frames[std::size_t(k)];
      if (frameCount > 1 && (!fr.orientation || !fr.position)) {
        scan.problems.push_back({f.path.string(),
                                 !fr.orientation ? "(0020,0037) ImageOrientationPatient" : "(0020,0032) ImagePositionPatient",
                                 "missing: the slice cannot be placed in its series"});
        break;
      }
      Stack* st = nullptr;
      for (auto& s : stacks)
        if (s.rows == f.rows && s.columns == f.columns && bool(s.orientation) == bool(fr.orientation) &&
            (!fr.orientation || sameOrientation(*s.orientation, *fr.orientation))) {
          st = &s;
          break;
        }
      if (!st) {
        stacks.push_back({f.rows, f.columns, fr.orientation, {}});
        st = &stacks.back();
      }
      st->frames.push_back({fi, k, 0.0});
    }
  }
  std::erase_if(stacks, [](const Stack& s) { return s.frames.empty(); });
  std::sort(stacks.begin(), stacks.end(), [](const Stack& a, const Stack& b) {
    const auto oa = a.orientation.value_or(std::array<double, 6>{}), ob = b.orientation.value_or(std::array<double, 6>{});
    return std::tuple(b.frames.size(), a.rows, a.columns, oa) < std::tuple(a.frames.size(), b.rows, b.columns, ob);
  });
  return stacks;
}

}  // namespace

std::vector<DicomSeries> groupDicom(DicomScan& scan, const DicomGroupOptions& options) {
  // Series in order of first appearance (files are in path order).
  std::map<std::pair<std::string, std::string>, std::vector<int>> bySeries;
  std::vector<std::pair<std::string, std::string>> order;
  for (int i = 0; i < int(scan.files.size()); ++i) {
    const auto& f = scan.files[std::size_t(i)];
    std::pair<std::string, std::string> key{f.studyUid, f.seriesUid.empty() ? "file:" + f.path.string() : f.seriesUid};
    auto [it, inserted] = bySeries.try_emplace(key);
    if (inserted) order.push_back(key);
    it->second.push_back(i);
  }
  std::vector<DicomSeries> all;
  for (const auto& key : order) {
    std::vector<Stack> stacks = stacksOf(scan, bySeries[key]);
    for (std::size_t si = 0; si < stacks.size(); ++si) {
      auto& st = stacks[si];
      const DicomFile& f = scan.files[std::size_t(st.frames.front().file)];
      DicomSeries s;
      s.studyUid = f.studyUid;
      s.seriesUid = f.seriesUid;
      s.frameOfReferenceUid = f.frameOfReferenceUid;
      s.modality = f.modality;
      s.description = f.seriesDescription;
      s.seriesNumber = f.seriesNumber;
      s.memberSeriesUids = {f.seriesUid};
      s.stack = int(si);
      s.stackCount = int(stacks.size());
      StackPlans planned = planStack(scan, st, options);
      if (planned.plans.empty()) continue;  // ambiguous: a problem names two of its files
      s.volumes = std::move(planned.plans);
      s.volumeKey = planned.key;
      s.volumeMeaning = planned.meaning;
      std::vector<int> stFiles;
      for (const auto& fr : st.frames) stFiles.push_back(fr.file);
      applySuv(scan, s, stFiles);
      all.push_back(std::move(s));
    }
  }
  mergeDynamic(scan, all);
  std::stable_sort(all.begin(), all.end(), [](const DicomSeries& a, const DicomSeries& b) {
    return std::tie(a.studyUid, a.seriesNumber, a.seriesUid, a.stack) < std::tie(b.studyUid, b.seriesNumber, b.seriesUid, b.stack);
  });
  return all;
}

}  // namespace vobj::io
