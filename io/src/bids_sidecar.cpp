// writeBidsSidecar(): dcm2niix-style JSON beside a NIfTI file.
#include "vobj/io/bids.h"

#include <nlohmann/json.hpp>

#include "vobj/core/atomic_file.h"
#include "vobj/core/error.h"

namespace vobj::io {

std::filesystem::path sidecarPath(const std::filesystem::path& niftiPath) {
  std::string name = niftiPath.filename().string();
  for (const char* ext : {".nii.gz", ".nii", ".hdr"}) {
    const std::string e(ext);
    if (name.size() > e.size() && name.compare(name.size() - e.size(), e.size(), e) == 0) {
      name.resize(name.size() - e.size());
      break;
    }
  }
  return niftiPath.parent_path() / (name + ".json");
}

namespace {
nlohmann::json splitValues(const std::string& joined) {
  nlohmann::json out = nlohmann::json::array();
  std::size_t at = 0;
  while (at <= joined.size()) {
    const std::size_t end = std::min(joined.find('\\', at), joined.size());
    out.push_back(joined.substr(at, end - at));
    at = end + 1;
  }
  return out;
}

nlohmann::json fourthValue(const VolumeMetadata& m) {
  if ((m.timeMeaning == "time" || m.timeMeaning == "phase") && m.timeValueMs) return *m.timeValueMs / 1000.0;
  if (m.timeMeaning == "echo" && m.echoTimeMs) return *m.echoTimeMs / 1000.0;
  if (m.timeMeaning == "b-value" && m.bValue) return *m.bValue;
  if (m.timeMeaning == "frame type") return m.frameType;
  return m.timeIndex;
}
}  // namespace

void writeBidsSidecar(std::span<const Volume> volumes, const std::filesystem::path& jsonPath) {
  if (volumes.empty()) throw ArgumentError("no volumes for a sidecar", ErrorContext{jsonPath.string(), "", ""});
  const VolumeMetadata& m = volumes.front().metadata;
  nlohmann::ordered_json j;
  if (!m.modality.empty()) j["Modality"] = m.modality;
  if (!m.manufacturer.empty()) j["Manufacturer"] = m.manufacturer;
  if (!m.seriesDescription.empty()) j["SeriesDescription"] = m.seriesDescription;
  if (m.seriesNumber) j["SeriesNumber"] = m.seriesNumber;
  if (!m.frameType.empty()) j["ImageType"] = splitValues(m.frameType);
  if (m.echoTimeMs && m.timeMeaning != "echo") j["EchoTime"] = *m.echoTimeMs / 1000.0;
  if (m.repetitionTimeMs) j["RepetitionTime"] = *m.repetitionTimeMs / 1000.0;
  // LPS direction cosines of rows and columns, as DICOM states them.
  const dmat4& w = volumes.front().worldFromVoxel();
  const dvec3 r = glm::normalize(dvec3(w[0])), c = glm::normalize(dvec3(w[1]));
  j["ImageOrientationPatientDICOM"] = {r.x + 0.0, r.y + 0.0, r.z + 0.0, c.x + 0.0, c.y + 0.0, c.z + 0.0};  // no -0
  if (volumes.size() > 1 && !m.timeMeaning.empty()) {
    j["FourthDimension"] = m.timeMeaning;
    j["FourthDimensionKey"] = m.timeKey;
    nlohmann::json values = nlohmann::json::array(), gradients = nlohmann::json::array();
    bool haveGradients = true;
    for (const Volume& v : volumes) {
      values.push_back(fourthValue(v.metadata));
      const auto& g = v.metadata.diffusionGradient;
      if (g) gradients.push_back({g->x, g->y, g->z});
      haveGradients = haveGradients && g.has_value();
    }
    j["FourthDimensionValues"] = values;
    if (m.timeMeaning == "b-value" && haveGradients) j["DiffusionGradients"] = gradients;
  }
  j["ConversionSoftware"] = "vobj";
  writeFileAtomically(jsonPath, j.dump(1, '\t') + "\n");
}

}  // namespace vobj::io
