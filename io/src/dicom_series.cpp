// groupDicom(): studies -> series -> stacks -> time points -> volume plans with geometry checks.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>
#include <set>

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
  if (ns > 1) {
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
    sliceVec = v * step;
  }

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

  VolumeMetadata& md = plan.metadata;
  md.modality = first.modality;
  md.frameOfReferenceUid = first.frameOfReferenceUid;
  md.studyInstanceUid = first.studyUid;
  md.seriesInstanceUid = first.seriesUid;
  md.seriesDescription = first.seriesDescription;
  md.valueUnit = valueUnitOf(first);
  md.monochrome1 = first.photometric == "MONOCHROME1";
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
  for (const auto& w : warnings) addUnique(md.warnings, w);
  return plan;
}

struct TimeKey {
  const char* name;
  std::optional<double> (*get)(const DicomFrame&);
};
const TimeKey kTimeKeys[] = {
    {"TemporalPositionIdentifier",
     [](const DicomFrame& f) { return f.temporalPosition ? std::optional<double>(*f.temporalPosition) : std::nullopt; }},
    {"TriggerTime", [](const DicomFrame& f) { return f.triggerTimeMs; }},
    {"NominalPercentageOfCardiacPhase", [](const DicomFrame& f) { return f.cardiacPhasePercent; }},
    {"AcquisitionTime", [](const DicomFrame& f) { return f.acquisitionTimeS; }},
};

// Splits one stack into time points (each one frame per position) and builds their plans.
std::vector<DicomVolumePlan> planStack(const DicomScan& scan, Stack& st) {
  dvec3 n(0, 0, 1);
  if (st.orientation) {
    const auto& o = *st.orientation;
    n = glm::normalize(glm::cross(dvec3(o[0], o[1], o[2]), dvec3(o[3], o[4], o[5])));
  }
  for (auto& fr : st.frames) {
    const auto& p = frameOf(scan, fr).position;
    fr.d = p ? glm::dot(*p, n) : 0.0;
  }
  std::stable_sort(st.frames.begin(), st.frames.end(), [](const FrameRef& a, const FrameRef& b) { return a.d < b.d; });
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
  std::vector<std::string> warnings;
  std::vector<std::vector<FrameRef>> times;
  std::vector<std::optional<double>> timeValueMs;
  if (most == 1) {
    times.push_back(st.frames);
    timeValueMs.push_back(std::nullopt);
  } else {
    const TimeKey* key = nullptr;
    for (const auto& k : kTimeKeys) {
      bool ok = true;
      for (const auto& p : positions) {
        std::set<double> values;
        for (const auto& fr : p) {
          const auto v = k.get(frameOf(scan, fr));
          if (!v || !values.insert(*v).second) {
            ok = false;
            break;
          }
        }
        if (!ok) break;
      }
      if (ok) {
        key = &k;
        break;
      }
    }
    if (!key) {
      std::size_t dup = 0;
      for (auto& p : positions) {
        dup += p.size() - 1;
        p.resize(1);
      }
      warnings.push_back(std::to_string(dup) +
                         " duplicate slice position(s) with no temporal key to tell them apart: the first file of each "
                         "position (in path order) was kept");
      std::vector<FrameRef> all;
      for (auto& p : positions) all.push_back(p.front());
      times.push_back(all);
      timeValueMs.push_back(std::nullopt);
    } else {
      times.resize(most);
      std::vector<std::vector<double>> values(most);
      for (auto& p : positions) {
        std::sort(p.begin(), p.end(), [&](const FrameRef& a, const FrameRef& b) {
          return *key->get(frameOf(scan, a)) < *key->get(frameOf(scan, b));
        });
        for (std::size_t t = 0; t < p.size(); ++t) {
          times[t].push_back(p[t]);
          values[t].push_back(*key->get(frameOf(scan, p[t])));
        }
      }
      if (least != most)
        warnings.push_back("slice positions hold " + std::to_string(least) + " to " + std::to_string(most) +
                           " time points: later time points miss slices");
      for (std::size_t t = 0; t < most; ++t) {
        const double mean = std::accumulate(values[t].begin(), values[t].end(), 0.0) / double(values[t].size());
        if (std::string(key->name) == "TriggerTime") {
          timeValueMs.push_back(mean);
        } else if (std::string(key->name) == "AcquisitionTime") {
          timeValueMs.push_back((mean - values[0].front()) * 1000.0);
        } else {
          // Ordered by TemporalPositionIdentifier or cardiac phase percentage: the time value is
          // still the trigger time when every frame of the time point carries one.
          double sum = 0.0;
          bool all = true;
          for (const auto& fr : times[t]) {
            const auto tt = frameOf(scan, fr).triggerTimeMs;
            if (!tt) {
              all = false;
              break;
            }
            sum += *tt;
          }
          timeValueMs.push_back(all && !times[t].empty() ? std::optional<double>(sum / double(times[t].size()))
                                                         : std::nullopt);
        }
      }
      warnings.push_back(std::to_string(most) + " time points told apart by " + key->name);
      const auto& cni = scan.files[std::size_t(st.frames.front().file)].cardiacNumberOfImages;
      if (cni && *cni > 0 && std::size_t(*cni) != most && std::string(key->name) != "AcquisitionTime")
        warnings.push_back("(0018,1090) CardiacNumberOfImages is " + std::to_string(*cni) + " but " + std::to_string(most) +
                           " time points were found");
    }
  }
  std::vector<DicomVolumePlan> plans;
  for (std::size_t t = 0; t < times.size(); ++t) {
    auto plan = buildPlan(scan, times[t], warnings);
    plan.metadata.timeIndex = int(t);
    plan.metadata.timeCount = int(times.size());
    plan.metadata.timeValueMs = timeValueMs[t];
    plans.push_back(std::move(plan));
  }
  return plans;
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
      p.metadata.warnings.push_back("time point " + std::to_string(t) + " of a dynamic series of " +
                                    std::to_string(group.size()) + " series ordered by AcquisitionTime");
      merged.volumes.push_back(std::move(p));
    }
    out.push_back(std::move(merged));
  }
  all = std::move(out);
}

}  // namespace

std::vector<DicomSeries> groupDicom(DicomScan& scan) {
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
    const auto& files = bySeries[key];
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
    for (std::size_t si = 0; si < stacks.size(); ++si) {
      auto& st = stacks[si];
      if (st.frames.empty()) continue;
      const DicomFile& f = scan.files[std::size_t(st.frames.front().file)];
      DicomSeries s;
      s.studyUid = f.studyUid;
      s.seriesUid = f.seriesUid;
      s.frameOfReferenceUid = f.frameOfReferenceUid;
      s.modality = f.modality;
      s.description = f.seriesDescription;
      s.seriesNumber = f.seriesNumber;
      s.memberSeriesUids = {f.seriesUid};
      s.volumes = planStack(scan, st);
      if (stacks.size() > 1)
        for (auto& v : s.volumes)
          v.metadata.warnings.push_back("series holds " + std::to_string(stacks.size()) +
                                        " stacks of different orientation or size; this is one of them");
      std::vector<int> stFiles;
      for (const auto& fr : st.frames) stFiles.push_back(fr.file);
      applySuv(scan, s, stFiles);
      all.push_back(std::move(s));
    }
  }
  mergeDynamic(scan, all);
  std::stable_sort(all.begin(), all.end(), [](const DicomSeries& a, const DicomSeries& b) {
    return std::tie(a.studyUid, a.seriesNumber) < std::tie(b.studyUid, b.seriesNumber);
  });
  return all;
}

}  // namespace vobj::io
