// SUV and DICOM time parsing.
#include "vobj/io/suv.h"

#include <cctype>
#include <chrono>
#include <cmath>
#include <string>

namespace vobj::io {

namespace {
std::string digitsOnly(const std::string& s, bool keepDot) {
  std::string out;
  for (char c : s) {
    if (std::isdigit(static_cast<unsigned char>(c)) || (keepDot && c == '.')) out += c;
    else if (c == ' ' || c == ':' || (!keepDot && c == '.')) continue;
    else break;  // '+' / '-' time-zone suffix or garbage ends the value
  }
  return out;
}
}  // namespace

std::optional<double> parseDicomTime(const std::string& tm) {
  const std::string s = digitsOnly(tm, true);
  const auto dot = s.find('.');
  const std::string whole = s.substr(0, dot);
  if (whole.size() < 2 || whole.size() > 6 || whole.size() % 2) return std::nullopt;
  const int hh = std::stoi(whole.substr(0, 2));
  const int mm = whole.size() >= 4 ? std::stoi(whole.substr(2, 2)) : 0;
  const int ss = whole.size() >= 6 ? std::stoi(whole.substr(4, 2)) : 0;
  double frac = 0.0;
  if (dot != std::string::npos && dot + 1 < s.size()) {
    const std::string f = s.substr(dot + 1);
    if (f.find('.') != std::string::npos) return std::nullopt;
    frac = std::stod("0." + f);
  }
  if (hh > 23 || mm > 59 || ss > 60) return std::nullopt;
  return hh * 3600.0 + mm * 60.0 + ss + frac;
}

std::optional<long> parseDicomDate(const std::string& da) {
  const std::string s = digitsOnly(da, false);
  if (s.size() != 8) return std::nullopt;
  const int y = std::stoi(s.substr(0, 4)), m = std::stoi(s.substr(4, 2)), d = std::stoi(s.substr(6, 2));
  const std::chrono::year_month_day ymd{std::chrono::year(y), std::chrono::month(unsigned(m)), std::chrono::day(unsigned(d))};
  if (!ymd.ok()) return std::nullopt;
  return long(std::chrono::sys_days(ymd).time_since_epoch().count());
}

std::optional<double> parseDicomDateTime(const std::string& dt) {
  const std::string s = digitsOnly(dt, true);
  if (s.size() < 8) return std::nullopt;
  const auto day = parseDicomDate(s.substr(0, 8));
  if (!day) return std::nullopt;
  double t = 0.0;
  if (s.size() > 8) {
    const auto tm = parseDicomTime(s.substr(8));
    if (!tm) return std::nullopt;
    t = *tm;
  }
  return double(*day) * 86400.0 + t;
}

SuvResult computeSuv(const DicomPetInfo& pet, const std::string& earliestAcquisitionDate,
                     const std::string& earliestAcquisitionTime) {
  SuvResult r;
  auto fail = [&](std::string why) {
    r.reason = std::move(why);
    return r;
  };
  if (pet.units != "BQML") return fail("(0054,1001) Units is '" + pet.units + "', not BQML");
  // START: activity decay-corrected to the scan start, so the dose is decayed to it too. ADMIN:
  // corrected to the injection, so the full injected dose applies. NONE: each slice holds the
  // activity at its own acquisition time, which one factor per volume cannot express.
  const bool admin = pet.decayCorrection == "ADMIN";
  if (pet.decayCorrection == "NONE")
    return fail("(0054,1102) DecayCorrection is NONE: values are not decay corrected, and SUV would need a "
                "per-slice decay factor");
  if (pet.decayCorrection != "START" && !admin)
    return fail("(0054,1102) DecayCorrection is '" + pet.decayCorrection + "', not START or ADMIN");
  if (!pet.correctedImage.empty() &&
      (pet.correctedImage.find("ATTN") == std::string::npos || pet.correctedImage.find("DECY") == std::string::npos))
    return fail("(0028,0051) CorrectedImage '" + pet.correctedImage + "' lacks ATTN or DECY");
  if (!pet.patientWeightKg || !(*pet.patientWeightKg > 0.0) || !std::isfinite(*pet.patientWeightKg))
    return fail("(0010,1030) PatientWeight missing or not positive");
  // PatientWeight is in kg (PS3.3 C.7.2.2). Above kMaxWeightKg it was almost certainly written in
  // grams or pounds by mistake; guessing which would give an SUV off by 1000 or 2.2, so none is given.
  constexpr double kMaxWeightKg = 650.0;  // above the heaviest humans recorded
  if (*pet.patientWeightKg > kMaxWeightKg)
    return fail("(0010,1030) PatientWeight " + std::to_string(*pet.patientWeightKg) +
                " kg is not plausible (grams or pounds instead of kg?)");
  if (!pet.totalDoseBq || !(*pet.totalDoseBq > 0.0) || !std::isfinite(*pet.totalDoseBq))
    return fail("(0018,1074) RadionuclideTotalDose missing or not positive");
  // RadionuclideTotalDose is in Bq. Below 1 MBq it was written in MBq or mCi (clinical doses are
  // 10^7 to 10^9 Bq, preclinical ones above 10^6).
  constexpr double kMinDoseBq = 1e6;
  if (*pet.totalDoseBq < kMinDoseBq)
    return fail("(0018,1074) RadionuclideTotalDose " + std::to_string(*pet.totalDoseBq) +
                " Bq is not plausible (MBq or mCi instead of Bq?)");
  if (!pet.halfLifeS || !(*pet.halfLifeS > 0.0) || !std::isfinite(*pet.halfLifeS))
    return fail("(0018,1075) RadionuclideHalfLife missing or not positive");

  if (admin) {  // values already refer to the injection time: no decay, no scan time needed
    r.factor = *pet.patientWeightKg * 1000.0 / *pet.totalDoseBq;
    r.scanTimeSource = "none (DecayCorrection ADMIN)";
    return r;
  }

  // Scan start: SeriesDate/Time, unless later than the earliest acquisition (some scanners reset
  // SeriesTime on reconstruction); then the earliest acquisition.
  const auto seriesTime = parseDicomTime(pet.seriesTime);
  const auto acqTime = parseDicomTime(earliestAcquisitionTime);
  if (!seriesTime && !acqTime) return fail("(0008,0031) SeriesTime and (0008,0032) AcquisitionTime missing");
  const auto seriesDay = parseDicomDate(pet.seriesDate);
  const auto acqDay = parseDicomDate(earliestAcquisitionDate);
  std::optional<double> scan, acq;
  if (seriesTime) scan = (seriesDay ? double(*seriesDay) * 86400.0 : 0.0) + *seriesTime;
  if (acqTime) acq = (acqDay ? double(*acqDay) * 86400.0 : (seriesDay ? double(*seriesDay) * 86400.0 : 0.0)) + *acqTime;
  r.scanTimeSource = "SeriesTime";
  if (!scan || (acq && *acq < *scan)) {
    scan = acq;
    r.scanTimeSource = "AcquisitionTime";
  }
  const bool scanHasDate = r.scanTimeSource == "SeriesTime" ? bool(seriesDay) : bool(acqDay || seriesDay);

  double decay = 0.0;
  if (const auto injDt = parseDicomDateTime(pet.injectionDateTime); injDt && scanHasDate) {
    decay = *scan - *injDt;
  } else {
    const auto inj = parseDicomTime(pet.injectionTime);
    if (!inj) {
      if (injDt) {  // date-time without a scan date: use its time of day
        const double tod = std::fmod(*injDt, 86400.0);
        decay = std::fmod(*scan, 86400.0) - tod;
      } else {
        return fail("(0018,1072) RadiopharmaceuticalStartTime missing");
      }
    } else {
      decay = std::fmod(*scan, 86400.0) - *inj;
    }
    if (decay < 0.0) decay += 86400.0;  // injected before midnight, scanned after
  }
  if (decay < 0.0) return fail("injection is after the scan start");
  if (decay > 86400.0) return fail("injection more than 24 h before the scan start");
  const double decayedDose = *pet.totalDoseBq * std::pow(2.0, -decay / *pet.halfLifeS);
  r.factor = *pet.patientWeightKg * 1000.0 / decayedDose;
  r.decaySeconds = decay;
  return r;
}

}  // namespace vobj::io
