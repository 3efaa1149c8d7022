#pragma once
// Opening studies: DICOM folders, DICOM files, DICOMDIRs and NIfTI files are scanned (headers
// only) into a list of series, and the series (and time points of a 4D series) a user picks are
// loaded in a background thread, one after the other, with progress and cancel. A series that
// fails reports its typed error and the others still load. No DCMTK or ITK type appears here
// (io/ hides them).
#include <QImage>
#include <QObject>
#include <QString>
#include <QStringList>
#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <QFutureWatcher>

#include "vobj/core/volume.h"
#include "vobj/render/scene/scene_file.h"

namespace vobj::io {
struct DicomScan;
struct DicomSeries;
}  // namespace vobj::io

namespace vobj::gui {

// One row of the series browser.
struct SeriesEntry {
  QString patient, study, date, description, modality;
  glm::ivec3 dims{0};
  dvec3 spacingMm{0.0};
  int timePoints = 1;
  QStringList warnings;
  QImage thumbnail;  // the middle slice as stored (greyscale, at most 64 pixels), null when unknown
  // Where a scene file finds it again: path, series UID, stack (io::LoadRequest).
  std::string path;
  std::string seriesUid;
  int stack = 0, stackCount = 1;
  int group = -1;  // index into StudyScan::groups (DICOM), -1 for NIfTI
};

struct StudyScan {
  std::vector<SeriesEntry> series;
  QStringList problems;  // files that could not be used: "path: (gggg,eeee) Keyword: message"
  std::shared_ptr<io::DicomScan> dicom;
  std::shared_ptr<std::vector<io::DicomSeries>> groups;
};

// Headers only: never decodes a pixel. Errors become problems, never exceptions.
StudyScan scanStudy(const QStringList& paths);

// The time points a user asks for: "0", "0, 3", "2-5", a mix of these, or "all"; 0-based as a
// scene file's time_index. Sorted, each once. Throws ArgumentError saying what is wrong for other
// text or an index outside [0, count).
std::vector<int> parseTimePoints(const QString& text, int count);

// Told after each file of a DICOM series is decoded (files done, files in the volume); returning
// false stops the decode (io::LoadCancelled). A NIfTI file is read in one go.
using SeriesProgress = std::function<bool(int done, int total)>;

// Time point `timeIndex` of `entry` and the source spec that names it in a scene file (with its
// time_index when the series has several; the id then ends in "-t<index>"). Throws vobj::Error.
std::shared_ptr<const Volume> loadSeries(const StudyScan& scan, const SeriesEntry& entry,
                                         render::SourceSpec* spec = nullptr, int timeIndex = 0,
                                         const SeriesProgress& progress = {});

// Scans and loads in a worker thread; signals arrive on the thread that owns the loader.
class StudyLoader : public QObject {
  Q_OBJECT
 public:
  explicit StudyLoader(QObject* parent = nullptr);
  ~StudyLoader() override;  // waits for the running job (a volume being decoded finishes)

  bool busy() const { return watcher_.isRunning(); }
  void scan(const QStringList& paths);
  // Loads scan.series[i] for every i in `which`, in that order: the time points timePoints[k] of
  // which[k] (each one object), the first when timePoints has no entry for it or an empty one.
  void load(const StudyScan& scan, const std::vector<int>& which, const std::vector<std::vector<int>>& timePoints = {});
  // Stops at the next file of the DICOM series being decoded (a NIfTI file once read); what was
  // loaded before stays.
  void cancel() { cancel_ = true; }
  void wait() { watcher_.waitForFinished(); }

 signals:
  void scanned(const vobj::gui::StudyScan& scan);
  void progress(int done, int total, const QString& what);
  void seriesLoaded(std::shared_ptr<const vobj::Volume> volume, const vobj::render::SourceSpec& spec);
  void seriesFailed(const QString& message);
  void finished(bool cancelled);  // after load(), not after scan()
  // After each file of a DICOM series is decoded: emitted from the loading thread, so a direct
  // connection acts before the next file (Cancel at a known file in tests); progress() is the
  // queued report of the same for display.
  void fileDecoded(int done, int total);

 private:
  QFutureWatcher<void> watcher_;
  std::atomic<bool> cancel_{false};
};

}  // namespace vobj::gui
