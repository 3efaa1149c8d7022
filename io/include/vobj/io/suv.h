#pragma once
// Body-weight SUV for PET following the QIBA FDG-PET/CT profile's vendor-neutral rules, and the
// DICOM date/time parsing it needs. Pure functions: testable without files.
#include <optional>
#include <string>

#include "vobj/io/dicom.h"

namespace vobj::io {

// Seconds since midnight of a DICOM TM ("HHMMSS.FFFFFF", "HHMM", "HH", also the old "HH:MM:SS").
std::optional<double> parseDicomTime(const std::string& tm);
// Days since 1970-01-01 of a DICOM DA ("YYYYMMDD", also the old "YYYY.MM.DD").
std::optional<long> parseDicomDate(const std::string& da);
// Seconds since 1970-01-01 of a DICOM DT ("YYYYMMDDHHMMSS.FFFFFF&ZZXX"; the offset is ignored).
std::optional<double> parseDicomDateTime(const std::string& dt);

struct SuvResult {
  std::optional<double> factor;  // Bq/ml * factor = SUVbw (g/ml)
  std::string reason;            // why factor is empty
  double decaySeconds = 0.0;     // injection to scan start, when a factor was computed
  std::string scanTimeSource;    // "SeriesTime" or "AcquisitionTime"
};

// SUVbw = activity concentration * weight[g] / (dose[Bq] * 2^(-decay / halfLife)).
// Requires Units BQML, DecayCorrection START (or ADMIN: already corrected to the injection, the
// dose is not decayed; NONE gives no factor), a plausible patient weight in kg (<= 650) and dose
// in Bq (>= 1 MBq), a positive half-life, and for START an injection time. Scan time is SeriesDate/Time
// unless it is later than the earliest acquisition of the series (`earliestAcquisition`, as DicomPetInfo with
// acquisitionDate/Time), then that. When the injection has no date, an injection later than the scan is taken
// as the day before (midnight).
SuvResult computeSuv(const DicomPetInfo& pet, const std::string& earliestAcquisitionDate,
                     const std::string& earliestAcquisitionTime);

}  // namespace vobj::io
