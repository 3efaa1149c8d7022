#include "study_loader.h"

#include <QDir>
#include <QFileInfo>
#include <QMetaObject>
#include <QtConcurrent/QtConcurrent>
#include <algorithm>
#include <cmath>
#include <filesystem>

#include "vobj/core/error.h"
#include "vobj/io/dicom.h"
#include "vobj/io/load.h"
#include "vobj/io/nifti.h"

namespace vobj::gui {

namespace {
QString q(const std::string& s) { return QString::fromStdString(s); }

QString problemLine(const std::string& path, const std::string& tag, const std::string& message) {
  return q(path) + ": " + (tag.empty() ? QString() : q(tag) + ": ") + q(message);
}

QString formatDate(const std::string& d) {  // DICOM DA "20070421" -> "2007-04-21"
  if (d.size() != 8) return q(d);
  return q(d.substr(0, 4) + "-" + d.substr(4, 2) + "-" + d.substr(6, 2));
}

void addNifti(StudyScan& out, const std::filesystem::path& path) {
  try {
    const auto infos = io::readNiftiInfo(path);
    if (infos.empty()) throw IoError("no volume in the file", ErrorContext{path.string()});
    const auto& first = infos.front();
    SeriesEntry e;
    e.description = q(path.filename().string());
    e.modality = q(first.metadata.modality);
    e.dims = first.dims;
    e.spacingMm = columnLengths(first.worldFromVoxel);
    e.timePoints = int(infos.size());
    for (const auto& w : first.metadata.warnings) e.warnings << q(w);
    e.path = path.string();
    out.series.push_back(std::move(e));
  } catch (const std::exception& ex) {
    out.problems << problemLine(path.string(), "", ex.what());
  }
}
// The middle slice of a plan, decoded alone (one file), windowed between its 1st and 99th
// percentile. A file that cannot be decoded gives no thumbnail: loading reports the error.
QImage thumbnailOf(const io::DicomScan& scan, const io::DicomVolumePlan& plan) {
  if (plan.slices.empty()) return {};
  const io::DicomSliceRef& ref = plan.slices[plan.slices.size() / 2];
  const io::DicomFile& file = scan.files[std::size_t(ref.file)];
  try {
    const std::vector<double> stored = io::decodeFrames(file);
    const std::size_t n = std::size_t(file.rows) * std::size_t(file.columns);
    if (file.rows <= 0 || file.columns <= 0 || stored.size() < n * std::size_t(ref.frame + 1)) return {};
    std::vector<double> v(stored.begin() + std::ptrdiff_t(n * std::size_t(ref.frame)),
                          stored.begin() + std::ptrdiff_t(n * std::size_t(ref.frame + 1)));
    std::vector<double> sorted = v;
    std::sort(sorted.begin(), sorted.end());
    const double lo = sorted[sorted.size() / 100], hi = std::max(sorted[sorted.size() * 99 / 100], lo + 1e-9);
    QImage img(file.columns, file.rows, QImage::Format_Grayscale8);
    for (int y = 0; y < file.rows; ++y) {
      uchar* row = img.scanLine(y);
      for (int x = 0; x < file.columns; ++x)
        row[x] = uchar(std::lround(255.0 * std::clamp((v[std::size_t(y) * std::size_t(file.columns) + std::size_t(x)] - lo) / (hi - lo), 0.0, 1.0)));
    }
    return img.scaled(64, 64, Qt::KeepAspectRatio, Qt::SmoothTransformation);
  } catch (const std::exception&) {
    return {};
  }
}
}  // namespace

StudyScan scanStudy(const QStringList& paths) {
  StudyScan out;
  std::vector<std::filesystem::path> dicomPaths;
  for (const QString& p : paths) {
    const std::filesystem::path path = p.toStdString();
    if (!std::filesystem::exists(path)) {
      out.problems << problemLine(path.string(), "", "no such file or folder");
    } else if (io::isNiftiPath(path) && std::filesystem::is_regular_file(path)) {
      addNifti(out, path);
    } else {
      dicomPaths.push_back(path);
    }
  }
  if (dicomPaths.empty()) return out;
  try {
    out.dicom = std::make_shared<io::DicomScan>(io::scanDicom(dicomPaths));
    out.groups = std::make_shared<std::vector<io::DicomSeries>>(io::groupDicom(*out.dicom));
  } catch (const std::exception& ex) {
    out.problems << problemLine(dicomPaths.front().string(), "", ex.what());
    return out;
  }
  for (const auto& p : out.dicom->problems) out.problems << problemLine(p.path, p.tag, p.message);
  // What a scene file names to find the series again: the one path the user gave, or the folder
  // of the series' first file when several were given.
  for (std::size_t g = 0; g < out.groups->size(); ++g) {
    const io::DicomSeries& s = (*out.groups)[g];
    if (s.volumes.empty()) continue;
    const io::DicomVolumePlan& plan = s.volumes.front();
    SeriesEntry e;
    const io::DicomFile* file = plan.slices.empty() ? nullptr : &out.dicom->files[std::size_t(plan.slices.front().file)];
    if (file) {
      e.patient = q(file->patientName);
      e.study = q(file->studyDescription.empty() ? file->studyUid : file->studyDescription);
      e.date = formatDate(file->pet.seriesDate.empty() ? file->pet.acquisitionDate : file->pet.seriesDate);
    }
    e.description = q(s.description);
    e.modality = q(s.modality);
    e.dims = plan.dims;
    e.spacingMm = columnLengths(plan.worldFromVoxel);
    e.timePoints = int(s.volumes.size());
    for (const auto& w : plan.metadata.warnings) e.warnings << q(w);
    e.thumbnail = thumbnailOf(*out.dicom, plan);
    e.path = dicomPaths.size() == 1 ? dicomPaths.front().string()
                                     : (file ? file->path.parent_path().string() : dicomPaths.front().string());
    e.seriesUid = s.seriesUid;
    e.stack = s.stack;
    e.stackCount = s.stackCount;
    e.group = int(g);
    out.series.push_back(std::move(e));
  }
  return out;
}

std::vector<int> parseTimePoints(const QString& text, int count) {
  const QString t = text.trimmed();
  std::vector<int> out;
  if (t.compare("all", Qt::CaseInsensitive) == 0) {
    for (int i = 0; i < count; ++i) out.push_back(i);
    return out;
  }
  const QString range = QString("time points run from 0 to %1").arg(count - 1);
  const auto index = [&](const QString& part) {
    bool ok = false;
    const int i = part.trimmed().toInt(&ok);
    if (!ok)
      throw ArgumentError("'" + part.trimmed().toStdString() +
                          "' is not a time point (write e.g. \"0\", \"0, 5\", \"2-4\" or \"all\")");
    if (i < 0 || i >= count) throw ArgumentError("no time point " + std::to_string(i) + ": " + range.toStdString());
    return i;
  };
  for (const QString& part : t.split(',', Qt::SkipEmptyParts)) {
    const QStringList ends = part.split('-');
    if (ends.size() == 2) {
      const int a = index(ends[0]), b = index(ends[1]);
      if (a > b) throw ArgumentError("time points " + part.trimmed().toStdString() + " run backwards");
      for (int i = a; i <= b; ++i) out.push_back(i);
    } else {
      out.push_back(index(part));
    }
  }
  if (out.empty()) throw ArgumentError("no time point given (" + range.toStdString() + ")");
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::shared_ptr<const Volume> loadSeries(const StudyScan& scan, const SeriesEntry& entry, render::SourceSpec* spec,
                                         int timeIndex, const SeriesProgress& progress) {
  if (timeIndex < 0 || timeIndex >= std::max(1, entry.timePoints))
    throw ArgumentError("series " + entry.description.toStdString() + " has no time point " + std::to_string(timeIndex));
  render::SourceSpec s;
  s.path = entry.path;
  s.resolved = std::filesystem::absolute(entry.path).lexically_normal();
  std::string id = entry.modality.toLower().toStdString();
  s.id = id.empty() ? "volume" : id;
  if (entry.timePoints > 1) {
    s.timeIndex = timeIndex;
    s.id += "-t" + std::to_string(timeIndex);
  }
  std::shared_ptr<const Volume> volume;
  if (entry.group >= 0) {
    if (!scan.dicom || !scan.groups || entry.group >= int(scan.groups->size()))
      throw ArgumentError("series " + entry.seriesUid + " is not part of this scan");
    s.seriesUid = entry.seriesUid;
    if (entry.stackCount > 1) s.stack = entry.stack;
    const auto& plans = (*scan.groups)[std::size_t(entry.group)].volumes;
    if (timeIndex >= int(plans.size()))
      throw ArgumentError("series " + entry.seriesUid + " has no time point " + std::to_string(timeIndex));
    volume = std::make_shared<const Volume>(io::loadPlan(*scan.dicom, plans[std::size_t(timeIndex)], 0, progress));
  } else {
    volume = std::make_shared<const Volume>(io::loadOne(entry.path, {"", s.timeIndex, std::nullopt, false}));
  }
  if (spec) *spec = std::move(s);
  return volume;
}

StudyLoader::StudyLoader(QObject* parent) : QObject(parent) {}

StudyLoader::~StudyLoader() {
  cancel_ = true;
  watcher_.waitForFinished();
}

void StudyLoader::scan(const QStringList& paths) {
  watcher_.waitForFinished();
  cancel_ = false;
  emit progress(0, 0, "Reading headers of " + paths.join(", "));
  watcher_.setFuture(QtConcurrent::run([this, paths] {
    StudyScan result = scanStudy(paths);
    QMetaObject::invokeMethod(this, [this, result] { emit scanned(result); }, Qt::QueuedConnection);
  }));
}

void StudyLoader::load(const StudyScan& scan, const std::vector<int>& which,
                       const std::vector<std::vector<int>>& timePoints) {
  watcher_.waitForFinished();
  cancel_ = false;
  // One job per (series, time point), in the order asked.
  std::vector<std::pair<int, int>> jobs;
  for (std::size_t k = 0; k < which.size(); ++k) {
    const bool given = k < timePoints.size() && !timePoints[k].empty();
    for (int t : given ? timePoints[k] : std::vector<int>{0}) jobs.push_back({which[k], t});
  }
  watcher_.setFuture(QtConcurrent::run([this, scan, jobs] {
    // Progress counts hundredths of a job, so the bar moves while one series decodes.
    const int total = int(jobs.size());
    int done = 0;
    for (const auto& [i, t] : jobs) {
      if (cancel_) break;
      const SeriesEntry& e = scan.series[std::size_t(i)];
      const QString what = e.modality + " " + e.description + (e.timePoints > 1 ? QString(", time point %1").arg(t) : "");
      QMetaObject::invokeMethod(this, [this, done, total, what] { emit progress(100 * done, 100 * total, "Loading " + what); },
                                Qt::QueuedConnection);
      const SeriesProgress files = [this, done, total, what](int decoded, int count) {
        emit fileDecoded(decoded, count);
        QMetaObject::invokeMethod(this, [this, done, total, what, decoded, count] {
          emit progress(100 * done + 100 * decoded / std::max(1, count), 100 * total,
                        QString("Loading %1: %2 of %3 files").arg(what).arg(decoded).arg(count));
        }, Qt::QueuedConnection);
        return !cancel_;
      };
      try {
        render::SourceSpec spec;
        auto volume = loadSeries(scan, e, &spec, t, files);
        QMetaObject::invokeMethod(this, [this, volume, spec] { emit seriesLoaded(volume, spec); }, Qt::QueuedConnection);
      } catch (const io::LoadCancelled&) {
        break;  // the series being decoded is dropped; what was loaded before stays
      } catch (const Error& ex) {
        const QString message = what + ": " + ex.kind() + ": " + QString::fromStdString(ex.what());
        QMetaObject::invokeMethod(this, [this, message] { emit seriesFailed(message); }, Qt::QueuedConnection);
      } catch (const std::exception& ex) {
        const QString message = what + ": " + QString::fromStdString(ex.what());
        QMetaObject::invokeMethod(this, [this, message] { emit seriesFailed(message); }, Qt::QueuedConnection);
      }
      ++done;
    }
    const bool cancelled = cancel_;
    QMetaObject::invokeMethod(this, [this, done, total, cancelled] {
      emit progress(100 * done, 100 * total, cancelled ? "Cancelled" : "Loaded");
      emit finished(cancelled);
    }, Qt::QueuedConnection);
  }));
}

}  // namespace vobj::gui
