// `vobj info PATH... [--json]`: every series and volume found (headers only, no pixel decode), and
// one line per file that could not be read. The JSON form is documented in docs/info-json.md.
#ifdef VOBJ_HAVE_IO
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "command.h"
#include "vobj/core/error.h"
#include "vobj/io/dicom.h"
#include "vobj/io/load.h"
#include "vobj/io/nifti.h"

namespace {

struct Opts {
  std::vector<std::string> paths;
  bool json = false, allowAmbiguous = false;
};

// A value that prints as zero at 5 decimals prints "0.00000", never "-0.00000".
double noNegZero(double v) { return std::abs(v) < 5e-6 ? 0.0 : v; }

nlohmann::json matrixJson(const vobj::dmat4& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({m[0][r], m[1][r], m[2][r], m[3][r]});
  return rows;
}

nlohmann::json volumeJson(const vobj::io::DicomVolumePlan& v) {
  const auto& md = v.metadata;
  const vobj::dvec3 sp = vobj::columnLengths(v.worldFromVoxel);
  nlohmann::json j{{"size", {v.dims.x, v.dims.y, v.dims.z}},
                   {"spacing", {sp.x, sp.y, sp.z}},
                   {"worldFromVoxel", matrixJson(v.worldFromVoxel)},
                   {"sourceSlices", v.slices.size()},
                   {"resampled", !v.resampleAt.empty()},
                   {"valueUnit", md.valueUnit},
                   {"timeIndex", md.timeIndex},
                   {"timeCount", md.timeCount},
                   {"timeValueMs", md.timeValueMs ? nlohmann::json(*md.timeValueMs) : nlohmann::json(nullptr)},
                   {"echoTimeMs", md.echoTimeMs ? nlohmann::json(*md.echoTimeMs) : nlohmann::json(nullptr)},
                   {"bValue", md.bValue ? nlohmann::json(*md.bValue) : nlohmann::json(nullptr)},
                   {"suvFactor", md.suvFactor ? nlohmann::json(*md.suvFactor) : nlohmann::json(nullptr)},
                   {"suvReason", md.suvReason},
                   {"monochrome1", md.monochrome1},
                   {"sourcePath", md.sourcePath},
                   {"warnings", md.warnings}};
  return j;
}

int runLoadNifti(const std::string& p, nlohmann::json& out, bool json) {
  try {
    const auto vols = vobj::io::readNiftiInfo(p);  // headers only, as for DICOM
    nlohmann::json s{{"path", p}, {"format", "nifti"}, {"volumes", nlohmann::json::array()}};
    for (const auto& v : vols) {
      const vobj::dvec3 sp = vobj::columnLengths(v.worldFromVoxel);
      s["volumes"].push_back({{"size", {v.dims.x, v.dims.y, v.dims.z}},
                              {"spacing", {sp.x, sp.y, sp.z}},
                              {"worldFromVoxel", matrixJson(v.worldFromVoxel)},
                              {"valueUnit", v.metadata.valueUnit},
                              {"timeIndex", v.metadata.timeIndex},
                              {"timeCount", v.metadata.timeCount},
                              {"warnings", v.metadata.warnings}});
    }
    if (!json) {
      std::printf("NIfTI %s: %zu volume(s) of %dx%dx%d\n", p.c_str(), vols.size(), vols.front().dims.x,
                  vols.front().dims.y, vols.front().dims.z);
    }
    out["series"].push_back(s);
    return 0;
  } catch (const vobj::Error& e) {
    out["problems"].push_back({{"path", p}, {"tag", e.context().tag}, {"message", e.message()}});
    if (!json) std::printf("unreadable %s: %s\n", p.c_str(), e.what());
    return 1;
  }
}

int run(const Opts& o) {
  nlohmann::json out{{"series", nlohmann::json::array()}, {"problems", nlohmann::json::array()}};
  std::vector<std::filesystem::path> dicomPaths;
  int rc = 0;
  for (const auto& p : o.paths) {
    if (vobj::io::isNiftiPath(p) && std::filesystem::is_regular_file(p)) rc |= runLoadNifti(p, out, o.json);
    else dicomPaths.emplace_back(p);
  }
  vobj::io::DicomScan scan;
  std::vector<vobj::io::DicomSeries> series;
  if (!dicomPaths.empty()) {
    scan = vobj::io::scanDicom(dicomPaths);
    series = vobj::io::groupDicom(scan, vobj::io::DicomGroupOptions{o.allowAmbiguous});
  }
  for (const auto& s : series) {
    nlohmann::json js{{"format", "dicom"},
                      {"studyInstanceUid", s.studyUid},
                      {"seriesInstanceUid", s.seriesUid},
                      {"memberSeriesUids", s.memberSeriesUids},
                      {"seriesNumber", s.seriesNumber},
                      {"modality", s.modality},
                      {"description", s.description},
                      {"frameOfReferenceUid", s.frameOfReferenceUid},
                      {"timePoints", s.volumes.size()},
                      {"stack", s.stack},
                      {"stackCount", s.stackCount},
                      {"volumeKey", s.volumeKey},
                      {"volumeMeaning", s.volumeMeaning},
                      {"volumes", nlohmann::json::array()}};
    for (const auto& v : s.volumes) js["volumes"].push_back(volumeJson(v));
    out["series"].push_back(js);
    if (!o.json) {
      const auto& v = s.volumes.front();
      const vobj::dvec3 sp = vobj::columnLengths(v.worldFromVoxel);
      std::printf("series %s  %s  #%d '%s'\n", s.seriesUid.c_str(), s.modality.c_str(), s.seriesNumber,
                  s.description.c_str());
      std::printf("  frame of reference %s\n", s.frameOfReferenceUid.c_str());
      if (s.stackCount > 1) std::printf("  stack %d of %d (vobj convert --stack %d)\n", s.stack, s.stackCount, s.stack);
      if (s.volumes.size() > 1)
        std::printf("  %zu volumes, 4th dimension %s, told apart by %s\n", s.volumes.size(), s.volumeMeaning.c_str(),
                    s.volumeKey.c_str());
      std::printf("  %zu time point(s)%s, %dx%dx%d voxels, spacing %.4g x %.4g x %.4g mm, unit '%s'\n", s.volumes.size(),
                  s.memberSeriesUids.size() > 1 ? " (one series each)" : "", v.dims.x, v.dims.y, v.dims.z, sp.x, sp.y,
                  sp.z, v.metadata.valueUnit.c_str());
      const auto& m = v.worldFromVoxel;
      for (int r = 0; r < 3; ++r)
        std::printf("  %s [%10.5f %10.5f %10.5f %12.5f]\n", r == 0 ? "worldFromVoxel" : "              ", noNegZero(m[0][r]),
                    noNegZero(m[1][r]), noNegZero(m[2][r]), noNegZero(m[3][r]));
      if (v.metadata.suvFactor) std::printf("  SUVbw factor %.6g (g/ml per Bq/ml)\n", *v.metadata.suvFactor);
      else if (!v.metadata.suvReason.empty()) std::printf("  no SUV: %s\n", v.metadata.suvReason.c_str());
      if (s.volumes.size() > 1) {
        std::printf("  times (ms):");
        for (const auto& t : s.volumes) {
          // + 0.0 after rounding: a time that rounds to zero prints "0", never "-0".
          if (t.metadata.timeValueMs) std::printf(" %.0f", std::round(*t.metadata.timeValueMs) + 0.0);
          else std::printf(" ?");
        }
        std::printf("\n");
      }
      for (const auto& w : v.metadata.warnings) std::printf("  warning: %s\n", w.c_str());
    }
  }
  for (const auto& p : scan.problems) {
    out["problems"].push_back({{"path", p.path}, {"tag", p.tag}, {"message", p.message}});
    if (!o.json)
      std::printf("not used %s: %s%s\n", p.path.c_str(), p.tag.empty() ? "" : (p.tag + ": ").c_str(), p.message.c_str());
  }
  // Tag strings are not always valid UTF-8 (a wrong SpecificCharacterSet, a corrupt file): such
  // bytes print as U+FFFD rather than losing every other file's entry with an exception.
  if (o.json) std::cout << out.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  if (out["series"].empty()) return 1;
  return rc;
}

vobj::cli::Registrar reg{"info", "List series and volumes (headers only) and unreadable files", [](CLI::App& sub) {
                           auto opts = std::make_shared<Opts>();
                           sub.add_option("paths", opts->paths, "DICOM files, folders, DICOMDIR, NIfTI files")
                               ->required();
                           sub.add_flag("--json", opts->json, "Print JSON (see docs/info-json.md)");
                           sub.add_flag("--allow-ambiguous", opts->allowAmbiguous,
                                        "List series whose repeated slice positions no key tells apart (one frame kept per position)");
                           return [opts] {
                             try {
                               return run(*opts);
                             } catch (const vobj::Error& e) {
                               std::fprintf(stderr, "vobj info: %s\n", e.what());
                               return 2;
                             }
                           };
                         }};

}  // namespace
#endif
