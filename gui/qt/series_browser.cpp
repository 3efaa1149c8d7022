#include "series_browser.h"

#include <QDialogButtonBox>
#include <QPushButton>
#include <QHeaderView>
#include <QIcon>
#include <QPixmap>
#include <QLabel>
#include <QListWidget>
#include <QTreeWidget>
#include <QVBoxLayout>

#include "vobj/core/error.h"

namespace vobj::gui {

SeriesBrowser::SeriesBrowser(const StudyScan& scan, QWidget* parent) : QDialog(parent) {
  setWindowTitle("Series");
  auto* layout = new QVBoxLayout(this);
  table_ = new QTreeWidget;
  table_->setObjectName("series");
  table_->setRootIsDecorated(false);
  table_->setHeaderLabels({"Patient", "Study", "Date", "Series", "Modality", "Size", "Spacing (mm)", "Time points",
                           "Load time points", "Warnings"});
  for (std::size_t i = 0; i < scan.series.size(); ++i) {
    const SeriesEntry& e = scan.series[i];
    counts_.push_back(e.timePoints);
    auto* item = new QTreeWidgetItem(table_);
    item->setData(0, Qt::UserRole, int(i));
    item->setText(0, e.patient);
    item->setText(1, e.study);
    item->setText(2, e.date);
    if (!e.thumbnail.isNull()) item->setIcon(3, QIcon(QPixmap::fromImage(e.thumbnail)));
    item->setText(3, e.description + (e.stackCount > 1 ? QString(" (stack %1 of %2)").arg(e.stack + 1).arg(e.stackCount) : ""));
    item->setText(4, e.modality);
    item->setText(5, QString("%1 x %2 x %3").arg(e.dims.x).arg(e.dims.y).arg(e.dims.z));
    item->setText(6, QString("%1 x %2 x %3")
                         .arg(e.spacingMm.x, 0, 'g', 4)
                         .arg(e.spacingMm.y, 0, 'g', 4)
                         .arg(e.spacingMm.z, 0, 'g', 4));
    item->setText(7, QString::number(e.timePoints));
    item->setText(kLoadColumn + 1, e.warnings.isEmpty() ? "" : QString::number(e.warnings.size()));
    item->setToolTip(kLoadColumn + 1, e.warnings.join("\n"));
    // Localizers and single slices are rarely what one wants to render.
    item->setCheckState(0, e.dims.z > 1 ? Qt::Checked : Qt::Unchecked);
    if (e.timePoints > 1) {
      item->setText(kLoadColumn, "0");
      item->setFlags(item->flags() | Qt::ItemIsEditable);
      item->setToolTip(kLoadColumn, QString("Time points to load, each as an object: 0 to %1 as in a scene file's "
                                            "time_index, e.g. \"0\", \"0, 5\", \"2-4\" or \"all\" (double-click to edit)")
                                        .arg(e.timePoints - 1));
    }
  }
  // Only the "Load time points" cells are edited (an editable item would edit any cell itself).
  table_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  connect(table_, &QTreeWidget::itemDoubleClicked, this, [this](QTreeWidgetItem* item, int column) {
    if (column == kLoadColumn && (item->flags() & Qt::ItemIsEditable)) table_->editItem(item, column);
  });
  table_->setIconSize(QSize(64, 64));
  table_->header()->setSectionResizeMode(QHeaderView::ResizeToContents);
  layout->addWidget(table_);
  problems_ = new QListWidget;
  problems_->setObjectName("problems");
  problems_->addItems(scan.problems);
  if (!scan.problems.isEmpty()) {
    layout->addWidget(new QLabel(QString("%1 files could not be used:").arg(scan.problems.size())));
    layout->addWidget(problems_);
  } else {
    problems_->hide();
  }
  error_ = new QLabel;
  error_->setObjectName("error");
  error_->setStyleSheet("color: #c0392b");
  error_->hide();
  layout->addWidget(error_);
  auto* buttons = new QDialogButtonBox(QDialogButtonBox::Ok | QDialogButtonBox::Cancel);
  buttons->button(QDialogButtonBox::Ok)->setText("Load");
  connect(buttons, &QDialogButtonBox::accepted, this, &QDialog::accept);
  connect(buttons, &QDialogButtonBox::rejected, this, &QDialog::reject);
  layout->addWidget(buttons);
  resize(900, 420);
}

std::vector<std::vector<int>> SeriesBrowser::timePoints() const {
  std::vector<std::vector<int>> out;
  for (int r = 0; r < table_->topLevelItemCount(); ++r) {
    const QTreeWidgetItem* item = table_->topLevelItem(r);
    if (item->checkState(0) != Qt::Checked) continue;
    const int series = item->data(0, Qt::UserRole).toInt();
    const int count = counts_[std::size_t(series)];
    if (count <= 1) {
      out.push_back({0});
      continue;
    }
    try {
      out.push_back(parseTimePoints(item->text(kLoadColumn), count));
    } catch (const ArgumentError& e) {
      throw ArgumentError("series '" + item->text(3).toStdString() + "': " + e.what());
    }
  }
  return out;
}

void SeriesBrowser::setTimePoints(int series, const QString& text) {
  for (int r = 0; r < table_->topLevelItemCount(); ++r)
    if (table_->topLevelItem(r)->data(0, Qt::UserRole).toInt() == series) table_->topLevelItem(r)->setText(kLoadColumn, text);
}

void SeriesBrowser::done(int result) {
  if (result == QDialog::Accepted) {
    try {
      (void)timePoints();
    } catch (const ArgumentError& e) {
      error_->setText(QString::fromStdString(e.what()));
      error_->show();
      return;  // stays open
    }
  }
  QDialog::done(result);
}

std::vector<int> SeriesBrowser::checked() const {
  std::vector<int> out;
  for (int r = 0; r < table_->topLevelItemCount(); ++r) {
    const QTreeWidgetItem* item = table_->topLevelItem(r);
    if (item->checkState(0) == Qt::Checked) out.push_back(item->data(0, Qt::UserRole).toInt());
  }
  return out;
}

}  // namespace vobj::gui
