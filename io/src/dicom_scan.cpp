// scanDicom(): file enumeration (folders, DICOMDIR) and parallel header reading.
#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcitem.h>
#include <dcmtk/dcmdata/dcmetinf.h>
#include <dcmtk/dcmdata/dcsequen.h>
#include <dcmtk/dcmdata/dcuid.h>

#include <algorithm>
#include <map>

#include "dicom_internal.h"
#include "vobj/core/error.h"
#include "vobj/core/parallel.h"
#include "vobj/io/dicom.h"

namespace vobj::io {

namespace fs = std::filesystem;

namespace {

bool isDicomDirName(const fs::path& p) {
  std::string n = p.filename().string();
  std::transform(n.begin(), n.end(), n.begin(), [](unsigned char c) { return char(std::toupper(c)); });
  return n == "DICOMDIR";
}

// A DICOMDIR by content (Media Storage Directory Storage), whatever its name: Philips DIRFILE
// trees nest one per folder. Reads the meta header only.
bool isDirectoryFile(const fs::path& p) {
  std::error_code ec;
  if (!fs::is_regular_file(p, ec) || !detail::looksLikeDicom(p, fs::file_size(p, ec))) return false;
  DcmFileFormat ff;
  try {
    if (ff.loadFile(p.c_str(), EXS_Unknown, EGL_noChange, DCM_MaxReadLength, ERM_metaOnly).bad()) return false;
  } catch (const std::exception&) {
    return false;  // read again as an image, which names what is wrong
  }
  OFString uid;
  ff.getMetaInfo()->findAndGetOFString(DCM_MediaStorageSOPClassUID, uid);
  return uid == UID_MediaStorageDirectoryStorage;
}

// Nested directory files deeper than this are a loop or a corrupt tree.
constexpr int kMaxDicomDirDepth = 8;

// Files referenced by a DICOMDIR's records (ReferencedFileID, relative to the DICOMDIR's folder);
// a referenced directory file is followed in turn.
std::vector<fs::path> dicomDirFiles(const fs::path& dicomdir, std::vector<DicomProblem>& problems, int depth = 0) {
  std::vector<fs::path> out;
  if (depth > kMaxDicomDirDepth) {
    problems.push_back({dicomdir.string(), "(0004,1500) ReferencedFileID",
                        "DICOMDIRs nested more than " + std::to_string(kMaxDicomDirDepth) + " deep: not followed"});
    return out;
  }
  DcmFileFormat ff;
  std::string unreadable;
  try {
    if (const OFCondition c = ff.loadFile(dicomdir.c_str()); c.bad()) unreadable = c.text();
  } catch (const std::exception& e) {
    // DCMTK throws standard exceptions too: a std::out_of_range for a directory record whose record
    // type is a string sized by a corrupt length (tests/fuzz/regressions/dicom_header).
    unreadable = std::string("DCMTK failed: ") + e.what();
  }
  if (!unreadable.empty()) {
    problems.push_back({dicomdir.string(), "", "unreadable DICOMDIR (" + unreadable + ")"});
    return out;
  }
  DcmSequenceOfItems* records = nullptr;
  if (ff.getDataset()->findAndGetSequence(DCM_DirectoryRecordSequence, records).bad() || !records) {
    problems.push_back({dicomdir.string(), "(0004,1220) DirectoryRecordSequence", "missing in DICOMDIR"});
    return out;
  }
  for (unsigned long i = 0; i < records->card(); ++i) {
    OFString id;
    if (records->getItem(i)->findAndGetOFStringArray(DCM_ReferencedFileID, id).bad() || id.empty()) continue;
    fs::path p = dicomdir.parent_path();
    std::string part;
    for (char c : std::string(id.c_str())) {
      if (c == '\\') {
        p /= detail::trim(part.c_str());
        part.clear();
      } else {
        part += c;
      }
    }
    p /= detail::trim(part.c_str());
    if (isDirectoryFile(p)) {
      for (auto& f : dicomDirFiles(p, problems, depth + 1)) out.push_back(std::move(f));
    } else {
      out.push_back(p);
    }
  }
  return out;
}

void collect(const fs::path& p, std::vector<fs::path>& files, std::vector<DicomProblem>& problems) {
  std::error_code ec;
  const auto st = fs::status(p, ec);
  if (ec || !fs::exists(st)) {
    problems.push_back({p.string(), "", "no such file or folder"});
    return;
  }
  if (fs::is_directory(st)) {
    // Inside a folder every file is read, so a DICOMDIR there adds nothing and is skipped.
    for (fs::recursive_directory_iterator it(p, fs::directory_options::skip_permission_denied, ec), end; it != end;
         it.increment(ec)) {
      if (ec) {
        problems.push_back({it->path().string(), "", "cannot list: " + ec.message()});
        break;
      }
      std::error_code fec;
      if (it->is_regular_file(fec) && !isDicomDirName(it->path())) files.push_back(it->path());
    }
    return;
  }
  if (isDicomDirName(p) || isDirectoryFile(p)) {
    for (auto& f : dicomDirFiles(p, problems)) files.push_back(f);
    return;
  }
  files.push_back(p);
}

}  // namespace

DicomScan scanDicom(const std::vector<fs::path>& paths, int threads) {
  DicomScan scan;
  std::vector<fs::path> files;
  for (const auto& p : paths) collect(p, files, scan.problems);
  std::sort(files.begin(), files.end());
  files.erase(std::unique(files.begin(), files.end()), files.end());

  std::vector<std::optional<DicomFile>> headers(files.size());
  std::vector<std::optional<DicomProblem>> errors(files.size());
  parallelFor(
      0, std::int64_t(files.size()),
      [&](std::int64_t i) {
        const auto& f = files[std::size_t(i)];
        try {
          headers[std::size_t(i)] = readDicomHeader(f);
        } catch (const Error& e) {
          errors[std::size_t(i)] = DicomProblem{f.string(), e.context().tag, e.message()};
        } catch (const std::exception& e) {
          errors[std::size_t(i)] = DicomProblem{f.string(), "", e.what()};
        }
      },
      threads, 8);
  // A second file of an instance is kept as an alternate of the first when both describe the same
  // image, so a corrupt copy that sorts first never hides a good one (loadPlan() falls back).
  std::map<std::string, std::size_t> bySop;  // SOPInstanceUID -> index into scan.files
  for (std::size_t i = 0; i < files.size(); ++i) {
    if (errors[i]) {
      // A nested directory file met in a folder walk (Philips DIRFILE): the folder's files are all
      // read anyway, so it adds nothing and is no problem.
      if (errors[i]->tag == "(0002,0002) MediaStorageSOPClassUID" && errors[i]->message == "is a DICOMDIR") continue;
      scan.problems.push_back(*errors[i]);
    } else if (headers[i]) {
      const std::string& uid = headers[i]->sopInstanceUid;
      if (!uid.empty()) {
        const auto [it, fresh] = bySop.emplace(uid, scan.files.size());
        if (!fresh) {
          DicomFile& kept = scan.files[it->second];
          const std::string diff = sameImageDifference(kept, *headers[i]);
          if (diff.empty()) {
            scan.problems.push_back({files[i].string(), "(0008,0018) SOPInstanceUID",
                                     "duplicate of " + kept.path.string() + " (" + uid +
                                         "): used only if that file's pixel data cannot be decoded"});
            kept.alternates.push_back(std::move(*headers[i]));
          } else {
            scan.problems.push_back({files[i].string(), diff,
                                     "duplicate of " + kept.path.string() + " (" + uid +
                                         ") whose header differs here: ignored"});
          }
          continue;
        }
      }
      scan.files.push_back(std::move(*headers[i]));
    }
  }
  return scan;
}

std::string sameImageDifference(const DicomFile& a, const DicomFile& b) {
  if (a.seriesUid != b.seriesUid) return "(0020,000E) SeriesInstanceUID";
  if (a.frameOfReferenceUid != b.frameOfReferenceUid) return "(0020,0052) FrameOfReferenceUID";
  if (a.rows != b.rows) return "(0028,0010) Rows";
  if (a.columns != b.columns) return "(0028,0011) Columns";
  if (a.numberOfFrames != b.numberOfFrames || a.frames.size() != b.frames.size()) return "(0028,0008) NumberOfFrames";
  if (a.samplesPerPixel != b.samplesPerPixel) return "(0028,0002) SamplesPerPixel";
  if (a.photometric != b.photometric) return "(0028,0004) PhotometricInterpretation";
  if (a.bitsAllocated != b.bitsAllocated) return "(0028,0100) BitsAllocated";
  if (a.bitsStored != b.bitsStored) return "(0028,0101) BitsStored";
  if (a.highBit != b.highBit) return "(0028,0102) HighBit";
  if (a.pixelRepresentation != b.pixelRepresentation) return "(0028,0103) PixelRepresentation";
  if (a.pixelPaddingValue != b.pixelPaddingValue) return "(0028,0120) PixelPaddingValue";
  for (std::size_t k = 0; k < a.frames.size(); ++k) {
    const DicomFrame &fa = a.frames[k], &fb = b.frames[k];
    if (fa.position != fb.position) return "(0020,0032) ImagePositionPatient";
    if (fa.orientation != fb.orientation) return "(0020,0037) ImageOrientationPatient";
    if (fa.pixelSpacing != fb.pixelSpacing) return "(0028,0030) PixelSpacing";
    if (fa.rescaleSlope != fb.rescaleSlope) return "(0028,1053) RescaleSlope";
    if (fa.rescaleIntercept != fb.rescaleIntercept) return "(0028,1052) RescaleIntercept";
    if (fa.triggerTimeMs != fb.triggerTimeMs) return "(0018,1060) TriggerTime";
    if (fa.temporalPosition != fb.temporalPosition) return "(0020,0100) TemporalPositionIdentifier";
    if (fa.cardiacPhasePercent != fb.cardiacPhasePercent) return "(0020,9241) NominalPercentageOfCardiacPhase";
    if (fa.acquisitionTimeS != fb.acquisitionTimeS) return "(0008,0032) AcquisitionTime";
  }
  return "";
}

}  // namespace vobj::io
