#pragma once
// Opening studies: DICOM folders, DICOM files, DICOMDIRs and NIfTI files are scanned (headers
// only) into a list of series, and the series a user picks are loaded in a background thread,
// one after the other, with progress and cancel. A series that fails reports its typed error and
// the others still load. No DCMTK or ITK type appears here (io/ hides them).
#include <QImage>
#include <QObject>
#include <QString>
#include <QStringList>
#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include <QFutureWatcher>

#include "vobj/core/volume.h"
#include "vobj/render/scene_file.h"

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

// The first time point of `entry` (a time series gives one object; the scene file's time_index
// picks another), and the source spec that names it in a scene file. Throws vobj::Error.
std::shared_ptr<const Volume> loadSeries(const StudyScan& scan, const SeriesEntry& entry,
                                         render::SourceSpec* spec = nullptr);

// Scans and loads in a worker thread; signals arrive on the thread that owns the loader.
class StudyLoader : public QObject {
  Q_OBJECT
 public:
  explicit StudyLoader(QObject* parent = nullptr);
  ~StudyLoader() override;  // waits for the running job (a volume being decoded finishes)

  bool busy() const { return watcher_.isRunning(); }
  void scan(const QStringList& paths);
  // Loads scan.series[i] for every i in `which`, in that order.
  void load(const StudyScan& scan, const std::vector<int>& which);
  // Stops after the volume being decoded; what was loaded before stays.
  void cancel() { cancel_ = true; }
  void wait() { watcher_.waitForFinished(); }

 signals:
  void scanned(const vobj::gui::StudyScan& scan);
  void progress(int done, int total, const QString& what);
  void seriesLoaded(std::shared_ptr<const vobj::Volume> volume, const vobj::render::SourceSpec& spec);
  void seriesFailed(const QString& message);
  void finished(bool cancelled);  // after load(), not after scan()

 private:
  QFutureWatcher<void> watcher_;
  std::atomic<bool> cancel_{false};
};

}  // namespace vobj::gui
