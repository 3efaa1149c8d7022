#pragma once
// The series browser: what a scan of a folder found (patient, study, date, series, modality,
// size, spacing, time points, warnings, a thumbnail of the middle slice) and the files it could
// not use; the user ticks the series to load and, for a 4D series, types the time points to load
// (each becomes an object; the first by default).
#include <QDialog>
#include <vector>

#include "study_loader.h"

class QTreeWidget;
class QListWidget;
class QLabel;

namespace vobj::gui {

class SeriesBrowser : public QDialog {
  Q_OBJECT
 public:
  explicit SeriesBrowser(const StudyScan& scan, QWidget* parent = nullptr);
  QTreeWidget& table() { return *table_; }
  QListWidget& problems() { return *problems_; }
  std::vector<int> checked() const;  // indices into scan.series, in table order
  // The time points to load of each checked() series (parseTimePoints of its "Load" cell). Throws
  // ArgumentError naming the series for text that is not a list of its time points.
  std::vector<std::vector<int>> timePoints() const;
  // Sets the "Load" cell of the row showing scan.series[series].
  void setTimePoints(int series, const QString& text);
  static constexpr int kLoadColumn = 8;  // after "Time points", before "Warnings"

 protected:
  void done(int result) override;  // Load refuses time points it cannot read, with the message

 private:
  QTreeWidget* table_ = nullptr;
  QListWidget* problems_ = nullptr;
  QLabel* error_ = nullptr;
  std::vector<int> counts_;  // time points of each scan.series entry
};

}  // namespace vobj::gui
