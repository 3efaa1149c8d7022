// scanDicom(): file enumeration (folders, DICOMDIR) and parallel header reading.
#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcitem.h>
#include <dcmtk/dcmdata/dcsequen.h>
#include <dcmtk/dcmdata/dcuid.h>

#include <algorithm>
#include <set>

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

// Files referenced by a DICOMDIR's records (ReferencedFileID, relative to the DICOMDIR's folder).
std::vector<fs::path> dicomDirFiles(const fs::path& dicomdir, std::vector<DicomProblem>& problems) {
  std::vector<fs::path> out;
  DcmFileFormat ff;
  if (ff.loadFile(dicomdir.c_str()).bad()) {
    problems.push_back({dicomdir.string(), "", "unreadable DICOMDIR"});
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
    out.push_back(p);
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
  if (isDicomDirName(p)) {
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
  std::set<std::string> seenSop;
  for (std::size_t i = 0; i < files.size(); ++i) {
    if (errors[i]) {
      scan.problems.push_back(*errors[i]);
    } else if (headers[i]) {
      if (!headers[i]->sopInstanceUid.empty() && !seenSop.insert(headers[i]->sopInstanceUid).second) {
        scan.problems.push_back({files[i].string(), "(0008,0018) SOPInstanceUID",
                                 "duplicate of an instance already read (" + headers[i]->sopInstanceUid + "): ignored"});
        continue;
      }
      scan.files.push_back(std::move(*headers[i]));
    }
  }
  return scan;
}

}  // namespace vobj::io
