#pragma once
// The series browser: what a scan of a folder found (patient, study, date, series, modality,
// size, spacing, time points, warnings, a thumbnail of the middle slice) and the files it could not use; the user ticks the
// series to load.
#include <QDialog>
#include <vector>

#include "study_loader.h"

class QTreeWidget;
class QListWidget;

namespace vobj::gui {

class SeriesBrowser : public QDialog {
  Q_OBJECT
 public:
  explicit SeriesBrowser(const StudyScan& scan, QWidget* parent = nullptr);
  QTreeWidget& table() { return *table_; }
  QListWidget& problems() { return *problems_; }
  std::vector<int> checked() const;  // indices into scan.series, in table order

 private:
  QTreeWidget* table_ = nullptr;
  QListWidget* problems_ = nullptr;
};

}  // namespace vobj::gui
