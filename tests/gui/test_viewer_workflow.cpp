// What a user does in the window, driven through the widgets (Qt Test, offscreen): open the
// generated DICOM phantoms in the background, browse their series, edit a transfer-function point
// with the mouse, move an object, add a clip plane, undo each; drop files on the window.
#include <gtest/gtest.h>

#include <QApplication>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QElapsedTimer>
#include <QLabel>
#include <QListWidget>
#include <QMimeData>
#include <QDir>
#include <QPushButton>
#include <QSlider>
#include <QWheelEvent>
#include <QSettings>
#include <QTest>
#include <QTreeWidget>
#include <QTimer>
#include <QUrl>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "main_window.h"
#include "properties_panel.h"
#include "render_view.h"
#include "series_browser.h"
#include "slice_view.h"
#include "study_loader.h"
#include "test_data.h"
#include "transfer_editor.h"
#include "vobj/core/error.h"
#include "vobj/core/parallel.h"
#include "vobj/registration/evaluation.h"
#include "vobj/render/phantoms/synthetic.h"

using namespace vobj;
using namespace vobj::gui;
namespace fs = std::filesystem;

namespace {
QApplication& app() { return *static_cast<QApplication*>(QCoreApplication::instance()); }

bool waitFor(const std::function<bool()>& done, int ms = 120000) {
  QElapsedTimer t;
  t.start();
  while (!done() && t.elapsed() < ms) app().processEvents(QEventLoop::AllEvents, 20);
  return done();
}

render::LoadedScene noScenes(const std::string& p) { throw IoError("cannot open", ErrorContext{p}); }

// The slice view's image once its worker has sampled the document's current plane.
const QImage& settled(SliceView& v) {
  EXPECT_TRUE(waitFor([&] { return !v.busy(); })) << "the slice view never caught up";
  return v.image();
}

// Sum of one channel over columns [x0, x1) of the image.
double channelSum(const QImage& img, int channel, int x0, int x1) {
  const QImage c = img.convertToFormat(QImage::Format_RGBA8888);
  double s = 0;
  for (int y = 0; y < c.height(); ++y) {
    const uchar* row = c.constScanLine(y);
    for (int x = x0; x < x1; ++x) s += row[4 * x + channel];
  }
  return s;
}
bool sameColumns(const QImage& a, const QImage& b, int x0, int x1) {
  for (int y = 0; y < a.height(); ++y)
    for (int x = x0; x < x1; ++x)
      if (a.pixel(x, y) != b.pixel(x, y)) return false;
  return true;
}

// Two balls in touching boxes, seen from the front (-y, +z up: world -x is the image's left):
// object 0 red on the left, object 1 blue on the right, each inside its own half of the image.
render::Scene redLeftBlueRight() {
  render::Scene s = render::synth::overlappingPair(0.0);
  s.objects[0].transfer = render::synth::rampTransfer(40.0f, 160.0f, {1, 0, 0}, 0.3f);
  s.objects[1].transfer = render::synth::rampTransfer(40.0f, 160.0f, {0, 0, 1}, 0.3f);
  for (auto& o : s.objects) o.material.specular = 0.0f;
  return s;
}

// redLeftBlueRight() in a shown window of the given size, and the view's first frame.
struct TwoBallsWindow {
  explicit TwoBallsWindow(int width = 900, int height = 600) {
    w.resize(width, height);
    w.show();
    app().processEvents();
    w.view().renderNow();
    first = w.view().image();
  }
  ViewModel vm{redLeftBlueRight()};
  MainWindow w{vm, noScenes};
  QImage first;
};
}  // namespace

TEST(ViewerWorkflow, OpensThePhantomDicomFoldersInTheBackground) {
  VOBJ_REQUIRE_DIR(test::sampleData("phantoms/ct"));
  ViewModel vm;
  MainWindow w(vm, noScenes);
  w.resize(700, 500);
  w.show();
  int finished = 0;
  QObject::connect(&w, &MainWindow::opened, [&] { ++finished; });
  w.openPaths({QString::fromStdString(test::sampleData("phantoms/ct").string()),
               QString::fromStdString(test::sampleData("phantoms/pet").string())},
              false);
  ASSERT_TRUE(waitFor([&] { return finished == 1 && !w.loader().busy(); }));
  EXPECT_TRUE(w.loadErrors().isEmpty()) << w.loadErrors().join("\n").toStdString();
  ASSERT_EQ(vm.objectCount(), 2);
  EXPECT_EQ(vm.object(0).source->volume().metadata.modality, "CT");
  EXPECT_EQ(vm.object(1).source->volume().metadata.modality, "PT");
  EXPECT_EQ(w.objectList().count(), 2);
  // The sources are named as a scene file names them: the folder and the series UID.
  for (const auto& s : vm.sourceSpecs()) {
    EXPECT_FALSE(s.seriesUid.empty());
    EXPECT_TRUE(fs::is_directory(s.resolved)) << s.resolved;
  }
  // Selecting an object shows its source.
  w.objectList().setCurrentRow(1);
  EXPECT_TRUE(w.sourceLabel().text().contains("phantoms/pet")) << w.sourceLabel().text().toStdString();
  EXPECT_TRUE(vm.dirty());
}

TEST(ViewerWorkflow, ABadFileShowsItsTypedErrorAndTheRestLoads) {
  VOBJ_REQUIRE_DIR(test::sampleData("phantoms/ct"));
  const fs::path dir = fs::temp_directory_path() / "vobj_viewer_bad";
  fs::create_directories(dir);
  std::ofstream(dir / "broken.nii") << "not a NIfTI header";
  ViewModel vm;
  MainWindow w(vm, noScenes);
  w.show();
  int finished = 0;
  QObject::connect(&w, &MainWindow::opened, [&] { ++finished; });
  w.openPaths({QString::fromStdString((dir / "broken.nii").string()),
               QString::fromStdString(test::sampleData("phantoms/ct").string()), "/nonexistent/study"},
              false);
  ASSERT_TRUE(waitFor([&] { return finished == 1 && !w.loader().busy(); }));
  ASSERT_EQ(vm.objectCount(), 1);  // the CT
  const QString errors = w.loadErrors().join("\n");
  EXPECT_TRUE(errors.contains("broken.nii")) << errors.toStdString();
  EXPECT_TRUE(errors.contains("/nonexistent/study: no such file or folder")) << errors.toStdString();
}

TEST(ViewerWorkflow, SeriesBrowserListsWhatTheHeadersSay) {
  VOBJ_REQUIRE_DIR(test::sampleData("phantoms/ct"));
  const StudyScan scan = scanStudy({QString::fromStdString(test::sampleData("phantoms").string())});
  ASSERT_GE(scan.series.size(), 3u);  // CT, PET, cardiac (the label NIfTI is not scanned as DICOM)
  SeriesBrowser b(scan);
  ASSERT_EQ(b.table().topLevelItemCount(), int(scan.series.size()));
  bool sawCardiac = false;
  for (int r = 0; r < b.table().topLevelItemCount(); ++r) {
    const QTreeWidgetItem* item = b.table().topLevelItem(r);
    const SeriesEntry& e = scan.series[std::size_t(item->data(0, Qt::UserRole).toInt())];
    EXPECT_EQ(item->text(4), e.modality);
    EXPECT_EQ(item->text(5), QString("%1 x %2 x %3").arg(e.dims.x).arg(e.dims.y).arg(e.dims.z));
    EXPECT_GT(e.spacingMm.x, 0.0);
    // A thumbnail of the middle slice, with contrast (not one flat grey).
    ASSERT_FALSE(e.thumbnail.isNull()) << e.description.toStdString();
    EXPECT_LE(std::max(e.thumbnail.width(), e.thumbnail.height()), 64);
    const QImage t = e.thumbnail.convertToFormat(QImage::Format_Grayscale8);
    int darkest = 255, brightest = 0;
    for (int y = 0; y < t.height(); ++y)
      for (int x = 0; x < t.width(); ++x) {
        darkest = std::min(darkest, int(t.constScanLine(y)[x]));
        brightest = std::max(brightest, int(t.constScanLine(y)[x]));
      }
    EXPECT_GT(brightest - darkest, 100) << e.description.toStdString();
    if (e.timePoints > 1) {
      sawCardiac = true;
      EXPECT_EQ(item->text(7), QString::number(e.timePoints));
    }
  }
  EXPECT_TRUE(sawCardiac) << "the cardiac phantom is a time series";
  EXPECT_EQ(b.checked().size(), scan.series.size());
}

TEST(ViewerWorkflow, TimePointsAreReadAsTheSeriesBrowserShowsThem) {
  EXPECT_EQ(parseTimePoints("0", 5), (std::vector<int>{0}));
  EXPECT_EQ(parseTimePoints(" 3, 0 ,1-2,2 ", 5), (std::vector<int>{0, 1, 2, 3}));
  EXPECT_EQ(parseTimePoints("ALL", 3), (std::vector<int>{0, 1, 2}));
  for (const char* bad : {"", "x", "5", "-1", "3-1", "1-", "0,,9"}) EXPECT_THROW(parseTimePoints(bad, 5), ArgumentError) << bad;
}

// A 4D series: the user types the time points to load; each becomes an object on that time point
// (its source names it by time_index, as a scene file does). Text that names no time point keeps
// the browser open with the message.
TEST(ViewerWorkflow, ChosenTimePointsOfA4dSeriesLoadAsObjects) {
  VOBJ_REQUIRE_DIR(test::sampleData("phantoms/cardiac"));
  const StudyScan scan = scanStudy({QString::fromStdString(test::sampleData("phantoms/cardiac").string())});
  ASSERT_EQ(scan.series.size(), 1u);
  const SeriesEntry& e = scan.series[0];
  ASSERT_GE(e.timePoints, 3);
  SeriesBrowser b(scan);
  EXPECT_EQ(b.timePoints(), (std::vector<std::vector<int>>{{0}}));  // the first by default
  b.setTimePoints(0, QString("0-%1").arg(e.timePoints + 3));
  EXPECT_THROW(b.timePoints(), ArgumentError);
  b.show();
  b.accept();  // Load: refused, the dialog stays
  EXPECT_TRUE(b.isVisible());
  EXPECT_TRUE(b.findChild<QLabel*>("error")->text().contains("no time point")) << b.findChild<QLabel*>("error")->text().toStdString();
  b.setTimePoints(0, QString("%1, 0").arg(e.timePoints - 1));
  b.accept();
  EXPECT_FALSE(b.isVisible());
  const std::vector<int> last{0, e.timePoints - 1};
  ASSERT_EQ(b.timePoints(), (std::vector<std::vector<int>>{last}));

  ViewModel vm;
  MainWindow w(vm, noScenes);
  w.loader().load(scan, b.checked(), b.timePoints());
  ASSERT_TRUE(waitFor([&] { return !w.loader().busy() && vm.objectCount() == 2; }));
  for (int k = 0; k < 2; ++k) {
    const render::SourceSpec& spec = vm.sourceSpecs()[std::size_t(k)];
    ASSERT_TRUE(spec.timeIndex.has_value());
    EXPECT_EQ(*spec.timeIndex, last[std::size_t(k)]);
    EXPECT_TRUE(QString::fromStdString(spec.id).endsWith(QString("-t%1").arg(last[std::size_t(k)])));
    // The voxels of that time point, as io/ reads it for a scene file's time_index.
    render::SourceSpec again;
    const auto direct = loadSeries(scan, e, &again, last[std::size_t(k)]);
    const Volume& v = vm.object(k).source->volume();
    ASSERT_EQ(v.dims(), direct->dims());
    for (std::int64_t i = 0; i < v.voxelCount(); i += 97) ASSERT_EQ(v.storedValue(std::size_t(i)), direct->storedValue(std::size_t(i)));
  }
  // Two phases of a beating heart differ.
  bool differ = false;
  const Volume &a = vm.object(0).source->volume(), &c = vm.object(1).source->volume();
  for (std::int64_t i = 0; i < a.voxelCount() && !differ; ++i) differ = a.storedValue(std::size_t(i)) != c.storedValue(std::size_t(i));
  EXPECT_TRUE(differ);
}

// Cancel stops within a series: at the next file decoded, not after the whole volume. The cancel
// comes at the third file of the CT phantom (from the loading thread, so at a known file); the
// series is dropped and loading ends as cancelled.
TEST(ViewerWorkflow, CancelStopsWithinASeries) {
  VOBJ_REQUIRE_DIR(test::sampleData("phantoms/ct"));
  const StudyScan scan = scanStudy({QString::fromStdString(test::sampleData("phantoms/ct").string())});
  ASSERT_EQ(scan.series.size(), 1u);
  ASSERT_GT(scan.series[0].dims.z, 20);
  StudyLoader loader;
  std::atomic<int> decoded{0};
  const auto cancelAtTheThird = QObject::connect(&loader, &StudyLoader::fileDecoded, &loader, [&](int done, int) {
    decoded = done;
    if (done == 3) loader.cancel();
  }, Qt::DirectConnection);
  int loaded = 0, failed = 0, ended = 0;
  bool cancelled = false;
  QObject::connect(&loader, &StudyLoader::seriesLoaded, [&] { ++loaded; });
  QObject::connect(&loader, &StudyLoader::seriesFailed, [&] { ++failed; });
  QObject::connect(&loader, &StudyLoader::finished, [&](bool c) {
    ++ended;
    cancelled = c;
  });
  loader.load(scan, {0});
  ASSERT_TRUE(waitFor([&] { return ended == 1; }));
  EXPECT_TRUE(cancelled);
  EXPECT_EQ(loaded, 0);
  EXPECT_EQ(failed, 0);  // a cancellation is no error
  // The other decoding threads finish the file each had begun, and start no more.
  EXPECT_LE(decoded.load(), 3 + defaultThreadCount() - 1);
  EXPECT_LT(decoded.load(), scan.series[0].dims.z);
  // Without a cancel the same loader loads it whole.
  QObject::disconnect(cancelAtTheThird);
  loader.load(scan, {0});
  ASSERT_TRUE(waitFor([&] { return ended == 2; }));
  EXPECT_FALSE(cancelled);
  EXPECT_EQ(loaded, 1);
}

TEST(ViewerWorkflow, DraggingATransferPointChangesOnlyThatObjectsPixelsAndUndoRestoresThem) {
  TwoBallsWindow t;
  ViewModel& vm = t.vm;
  MainWindow& w = t.w;
  const QImage before = t.first;
  const int half = before.width() / 2;
  ASSERT_GT(channelSum(before, 2, half, before.width()), 0.0);  // blue on the right
  ASSERT_GT(channelSum(before, 0, 0, half), 0.0);               // red on the left

  vm.select(1);
  TransferEditor& ed = w.properties().transferEditor();
  ASSERT_EQ(ed.objectIndex(), 1);
  ASSERT_EQ(vm.transfer(1).points().size(), 2u);
  // Drag the opaque end point (value 160, alpha 0.3) down to the axis: alpha 0.
  const QPoint from = ed.pointPosition(1).toPoint();
  const QPoint to(from.x(), ed.height() - 1);
  QTest::mousePress(&ed, Qt::LeftButton, {}, from);
  QMouseEvent move(QEvent::MouseMove, QPointF(QPoint(from.x(), (from.y() + to.y()) / 2)), ed.mapToGlobal(QPointF(from)),
                   Qt::NoButton, Qt::LeftButton, {});
  QApplication::sendEvent(&ed, &move);
  QMouseEvent move2(QEvent::MouseMove, QPointF(to), ed.mapToGlobal(QPointF(to)), Qt::NoButton, Qt::LeftButton, {});
  QApplication::sendEvent(&ed, &move2);
  QTest::mouseRelease(&ed, Qt::LeftButton, {}, to);
  EXPECT_EQ(vm.transfer(1).points()[1].alpha, 0.0f);
  EXPECT_NEAR(vm.transfer(1).points()[1].value, 160.0f, 2.0f);  // moved straight down (a pixel's worth)
  w.view().renderNow();
  const QImage after = w.view().image();
  // The blue ball is gone; the red half did not change by a single pixel.
  EXPECT_EQ(channelSum(after, 2, half, after.width()), 0.0);
  EXPECT_TRUE(sameColumns(before, after, 0, half - 1));
  // The whole drag is one undo step.
  vm.undo();
  w.view().renderNow();
  EXPECT_EQ(w.view().image(), before);
}

TEST(ViewerWorkflow, AddingAndRemovingTransferPointsWithTheMouse) {
  TwoBallsWindow t;
  ViewModel& vm = t.vm;
  MainWindow& w = t.w;
  vm.select(0);
  TransferEditor& ed = w.properties().transferEditor();
  const QPoint empty(ed.width() / 2, ed.height() / 4);
  ASSERT_EQ(ed.pointNear(empty), -1);
  QTest::mouseDClick(&ed, Qt::LeftButton, {}, empty);
  ASSERT_EQ(vm.transfer(0).points().size(), 3u);
  const auto [value, alpha] = ed.valueAt(empty);
  int added = -1;
  for (int i = 0; i < 3; ++i)
    if (vm.transfer(0).points()[std::size_t(i)].value == value) added = i;
  ASSERT_GE(added, 0);
  EXPECT_NEAR(vm.transfer(0).points()[std::size_t(added)].alpha, alpha, 1e-6);
  QTest::mouseClick(&ed, Qt::RightButton, {}, ed.pointPosition(added).toPoint());
  EXPECT_EQ(vm.transfer(0).points().size(), 2u);
}

TEST(ViewerWorkflow, PresetMoveAndClipPlaneFromThePanelEachUndo) {
  TwoBallsWindow t;
  ViewModel& vm = t.vm;
  MainWindow& w = t.w;
  const QImage original = t.first;
  vm.select(0);
  PropertiesPanel& p = w.properties();

  // Move the red ball 30 mm along +x (towards the blue one) in the position fields.
  const double x0 = vm.object(0).worldFromObject[3][0];
  p.translate(0).setValue(x0 + 30.0);
  EXPECT_DOUBLE_EQ(vm.object(0).worldFromObject[3][0], x0 + 30.0);
  w.view().renderNow();
  EXPECT_NE(w.view().image(), original);
  vm.undo();
  EXPECT_DOUBLE_EQ(p.translate(0).value(), x0);  // the field follows the undo
  w.view().renderNow();
  EXPECT_EQ(w.view().image(), original);

  // Turning the ball about z through its centre keeps the centre where it is.
  const dvec3 centre = transformPoint(vm.object(0).worldFromVoxel(), dvec3(31.5));
  p.rotate(2, 90.0);
  EXPECT_NEAR(glm::length(transformPoint(vm.object(0).worldFromVoxel(), dvec3(31.5)) - centre), 0.0, 1e-9);
  const dvec3 xAxis = transformVector(vm.object(0).worldFromObject, dvec3(1, 0, 0));
  EXPECT_NEAR(glm::length(xAxis - dvec3(0, 1, 0)), 0.0, 1e-12);  // +x turned onto +y
  vm.undo();
  EXPECT_EQ(vm.object(0).worldFromObject[0], glm::dvec4(1, 0, 0, 0));

  // A clip plane through the red ball's centre, normal +x: its right half stays.
  p.addClipPlane(0);
  ASSERT_EQ(vm.object(0).clipPlanes.size(), 1u);
  w.view().renderNow();
  const QImage clipped = w.view().image();
  EXPECT_LT(channelSum(clipped, 0, 0, clipped.width()), 0.8 * channelSum(original, 0, 0, original.width()));
  // Moving it in the offset field (one undo step however many times it changes).
  p.clipOffset().setValue(p.clipOffset().value() - 5.0);
  p.clipOffset().setValue(p.clipOffset().value() - 5.0);
  vm.undo();
  EXPECT_EQ(vm.object(0).clipPlanes.size(), 1u);
  vm.undo();
  EXPECT_TRUE(vm.object(0).clipPlanes.empty());
  w.view().renderNow();
  EXPECT_EQ(w.view().image(), original);

  // A preset replaces the function; undo brings the old one back.
  const auto tf = vm.transfer(0).points();  // ramp 40..160
  p.applyPreset("Ramp");                       // placed on the histogram: starts at another value
  EXPECT_NE(vm.transfer(0).points()[0].value, tf[0].value);
  EXPECT_EQ(vm.undoText(), "Transfer function of left");
  vm.undo();
  EXPECT_EQ(vm.transfer(0).points()[0].value, tf[0].value);
}

TEST(ViewerWorkflow, DroppedFilesAreOpened) {
  VOBJ_REQUIRE_DIR(test::sampleData("phantoms/ct"));
  ViewModel vm;
  MainWindow w(vm, noScenes);
  w.show();
  int finished = 0;
  QObject::connect(&w, &MainWindow::opened, [&] { ++finished; });
  QMimeData mime;
  mime.setUrls({QUrl::fromLocalFile(QString::fromStdString(test::sampleData("phantoms/ct_labels.nii.gz").string()))});
  QDragEnterEvent enter(QPoint(10, 10), Qt::CopyAction, &mime, Qt::LeftButton, {});
  QApplication::sendEvent(&w, &enter);
  EXPECT_TRUE(enter.isAccepted());
  // The browser is modal: accept it when it appears.
  QTimer accept;
  QObject::connect(&accept, &QTimer::timeout, [] {
    for (QWidget* top : QApplication::topLevelWidgets())
      if (auto* b = qobject_cast<SeriesBrowser*>(top); b && b->isVisible()) b->accept();
  });
  accept.start(50);
  QDropEvent drop(QPointF(10, 10), Qt::CopyAction, &mime, Qt::LeftButton, {});
  QApplication::sendEvent(&w, &drop);
  ASSERT_TRUE(waitFor([&] { return finished == 1 && !w.loader().busy(); }));
  EXPECT_EQ(vm.objectCount(), 1);
}

TEST(ViewerWorkflow, SliceViewsShareTheCursorAndWindowLevelUndoes) {
  TwoBallsWindow t(1000, 800);  // balls of value 200 in 0 (float volumes)
  ViewModel& vm = t.vm;
  MainWindow& w = t.w;
  SliceView& axial = w.slice(0);
  SliceView& coronal = w.slice(1);
  ASSERT_GT(axial.width(), 50);
  const QImage before = settled(axial).copy();
  // Soft tissue (W 400, L 40): 200 maps to grey (200 - (-160)) / 400 = 0.9; bone (W 2000, L 300)
  // to (200 - (-700)) / 2000 = 0.45: the balls get darker, the background (0) too.
  w.windowPresets().setCurrentIndex(3);
  emit w.windowPresets().activated(3);  // as a user's choice does
  EXPECT_EQ(vm.windowLevel().window, 2000.0);
  const QImage bone = axial.image().copy();
  EXPECT_NE(bone, before);
  // A pixel at the centre of the left ball: find it from the geometry.
  const dvec3 leftCentre = transformPoint(vm.object(0).worldFromVoxel(), dvec3(31.5));
  vm.setCursor(leftCentre);
  const glm::dvec2 px = axial.geometry().pixelOf(leftCentre);
  const QColor c = settled(axial).pixelColor(int(px.x), int(px.y));
  EXPECT_NEAR(c.red(), 0.45 * 255, 1.5);
  EXPECT_TRUE(axial.valueAt(QPointF(px.x + 0.5, px.y + 0.5)).contains("left 200")) << axial.valueAt(QPointF(px.x, px.y)).toStdString();
  vm.undo();  // the window/level
  EXPECT_EQ(vm.windowLevel().window, 400.0);
  vm.setCursor(vm.cursor());  // no change
  const QColor soft = settled(axial).pixelColor(int(px.x), int(px.y));
  EXPECT_NEAR(soft.red(), 0.9 * 255, 1.5);

  // A click on the coronal view moves the cursor there; the axial view's plane follows its z.
  const QPoint click(coronal.width() / 3, coronal.height() / 3);
  QTest::mouseClick(&coronal, Qt::LeftButton, {}, click);
  const dvec3 at = coronal.geometry().worldAt(click.x() - 0.5, click.y() - 0.5);
  EXPECT_NEAR(glm::length(vm.cursor() - at), 0.0, 1e-9);
  EXPECT_NEAR(axial.geometry().worldAt(0, 0).z, at.z, 1e-9);
  // The click recorded no edit: the undone window/level can still be redone.
  EXPECT_TRUE(vm.canRedo());
  EXPECT_EQ(vm.redoText(), "Window/level");
}

// The slice views sample in a worker: dragging a slice slider through many positions does not
// wait for each plane; the requests in between are skipped (the one running, then the latest),
// and the image shown ends as the synchronous sampling of the final plane.
TEST(ViewerWorkflow, SliceSlidersSampleInTheBackgroundAndTheLatestPlaneWins) {
  TwoBallsWindow t(1000, 800);
  ViewModel& vm = t.vm;
  MainWindow& w = t.w;
  SliceView& axial = w.slice(0);
  QSlider& slider = w.sliceSlider(0);
  EXPECT_EQ(slider.value(), 500);  // the cursor starts at the centre
  slider.setValue(800);
  settled(axial);
  EXPECT_EQ(axial.image(), axial.synchronousImage());
  int shown = 0;
  QObject::connect(&axial, &SliceView::imageShown, [&] { ++shown; });
  const auto [lo, hi] = vm.visibleBounds();
  for (int v = 0; v <= 500; v += 10) slider.setValue(v);  // one drag, no event handled meanwhile
  EXPECT_NEAR(vm.cursor().z, 0.5 * (lo.z + hi.z), 1e-9);
  EXPECT_TRUE(axial.busy());
  const QImage& middle = settled(axial);
  EXPECT_EQ(shown, 2);  // the first position's plane, then the last one's; none in between
  EXPECT_EQ(middle, axial.synchronousImage());
  EXPECT_NEAR(axial.geometry().worldAt(0, 0).z, vm.cursor().z, 1e-9);
  // Through the balls' centres their discs are widest; at the bottom edge nothing is inside them.
  const auto bright = [](const QImage& img) {
    int n = 0;
    for (int y = 0; y < img.height(); ++y)
      for (int x = 0; x < img.width(); ++x) n += qGray(img.pixel(x, y)) > 128;
    return n;
  };
  const int discs = bright(middle);
  EXPECT_GT(discs, 1000);
  slider.setValue(0);
  EXPECT_NEAR(vm.cursor().z, lo.z, 1e-9);
  EXPECT_LT(bright(settled(axial)), discs / 10);
  EXPECT_EQ(axial.image(), axial.synchronousImage());
  // The wheel steps the plane by one pixel of the view per notch, towards the head.
  const double z = vm.cursor().z;
  QWheelEvent wheel(QPointF(10, 10), axial.mapToGlobal(QPointF(10, 10)), QPoint(), QPoint(0, 240), Qt::NoButton,
                    Qt::NoModifier, Qt::NoScrollPhase, false);
  QApplication::sendEvent(&axial, &wheel);
  EXPECT_NEAR(vm.cursor().z - z, 2.0 * glm::length(axial.geometry().right), 1e-9);
  EXPECT_GT(w.sliceSlider(0).value(), 0);  // the slider follows the cursor
  // Window/level recolours the samples there, at once.
  settled(axial);
  vm.setWindowLevel({2000.0, 300.0});
  EXPECT_FALSE(axial.busy());
  EXPECT_EQ(axial.image(), axial.synchronousImage());
  EXPECT_EQ(vm.undoText(), "Window/level");  // the only edit: moving the cursor recorded nothing
}

namespace {
void drag(QWidget& w, Qt::KeyboardModifiers mods, QPoint from, QPoint to) {
  QTest::mousePress(&w, Qt::LeftButton, mods, from);
  QMouseEvent move(QEvent::MouseMove, QPointF(to), w.mapToGlobal(QPointF(to)), Qt::NoButton, Qt::LeftButton, mods);
  QApplication::sendEvent(&w, &move);
  QTest::mouseRelease(&w, Qt::LeftButton, mods, to);
}
}  // namespace

// Shift + drag moves the selected object with the mouse; Ctrl + drag pushes its clip plane. The
// camera looks from the front at the objects' depth: a pixel is 2 d tan(fov / 2) / height mm there.
TEST(ViewerWorkflow, DirectManipulationInThe3DViewMovesTheObjectAndItsClipPlane) {
  TwoBallsWindow t(900, 700);
  ViewModel& vm = t.vm;
  MainWindow& w = t.w;
  RenderView& view = w.view();
  const auto& cam = vm.scene().camera;
  const double mmPerPixel =
      2.0 * glm::length(cam.position - cam.target) * std::tan(glm::radians(cam.fovDegrees) / 2) / view.height();
  vm.select(1);
  const dvec3 before = transformPoint(vm.object(1).worldFromObject, dvec3(0.0));
  const QPoint c(view.width() / 2, view.height() / 2);
  drag(view, Qt::ShiftModifier, c, c + QPoint(40, -10));
  const dvec3 after = transformPoint(vm.object(1).worldFromObject, dvec3(0.0));
  EXPECT_NEAR(after.x - before.x, 40 * mmPerPixel, 1e-9);  // screen right is +x from the front
  EXPECT_NEAR(after.z - before.z, 10 * mmPerPixel, 1e-9);  // screen up is +z
  EXPECT_NEAR(after.y, before.y, 1e-9);
  EXPECT_EQ(cam.position, vm.scene().camera.position);  // the camera stayed
  vm.undo();
  EXPECT_EQ(transformPoint(vm.object(1).worldFromObject, dvec3(0.0)), before);

  // A plane with normal +x through the blue ball's centre, pushed 25 pixels to the right.
  w.properties().addClipPlane(0);
  const double d0 = vm.object(1).clipPlanes[0].offset;
  drag(view, Qt::ControlModifier, c, c + QPoint(25, 0));
  EXPECT_NEAR(vm.object(1).clipPlanes[0].offset - d0, 25 * mmPerPixel, 1e-9);
  EXPECT_EQ(vm.undoText(), "Move clip plane of right");
  vm.undo();
  EXPECT_EQ(vm.object(1).clipPlanes[0].offset, d0);

  // Ctrl + Shift + drag turns it: 30 pixels to the right is 15 degrees about the screen's up axis
  // (+z from the front), so the normal stays horizontal; the plane keeps its distance from the
  // ball's centre; 20 pixels down then turns it 10 degrees about the screen's right axis (+x), which
  // keeps its x component and lifts its y component of sin 15 degrees by sin 10 degrees.
  const render::ClipPlane p0 = vm.object(1).clipPlanes[0];
  // Clip planes live in object space, the source's patient space: the centre of its voxel box.
  const Volume& ball = vm.object(1).source->volume();
  const dvec3 centre = ball.worldPosition((dvec3(ball.dims()) - 1.0) * 0.5);
  const auto distance = [&](const render::ClipPlane& p) {
    return (glm::dot(p.normal, centre) - p.offset) / glm::length(p.normal);
  };
  drag(view, Qt::ControlModifier | Qt::ShiftModifier, c, c + QPoint(30, 0));
  const render::ClipPlane p1 = vm.object(1).clipPlanes[0];
  const double degrees = glm::degrees(
      std::acos(std::clamp(glm::dot(glm::normalize(p0.normal), glm::normalize(p1.normal)), -1.0, 1.0)));
  EXPECT_NEAR(degrees, 15.0, 1e-6);
  EXPECT_NEAR(p1.normal.z, 0.0, 1e-9);
  EXPECT_NEAR(distance(p1), distance(p0), 1e-9);
  EXPECT_EQ(vm.undoText(), "Turn clip plane of right");
  EXPECT_EQ(cam.position, vm.scene().camera.position);  // the camera stayed
  drag(view, Qt::ControlModifier | Qt::ShiftModifier, c, c + QPoint(0, 20));
  const render::ClipPlane p2 = vm.object(1).clipPlanes[0];
  EXPECT_NEAR(glm::normalize(p2.normal).x, glm::normalize(p1.normal).x, 1e-9);
  EXPECT_NEAR(std::abs(glm::normalize(p2.normal).z),
              std::sin(glm::radians(15.0)) * std::sin(glm::radians(10.0)), 1e-9);
  vm.undo();
  vm.undo();
  EXPECT_EQ(vm.object(1).clipPlanes[0].normal, p0.normal);
  EXPECT_EQ(vm.object(1).clipPlanes[0].offset, p0.offset);
}

namespace {
// Centroid and extent (pixels) of the pixels where blue dominates: the right ball.
struct BlueSpot {
  double x = 0, y = 0;
  int left = 1 << 30, right = -1, top = 1 << 30, bottom = -1;
  int count = 0;
};
BlueSpot blueSpot(const QImage& img) {
  BlueSpot b;
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) {
      const QColor c = img.pixelColor(x, y);
      if (c.blue() < 20 || c.blue() < 2 * c.red()) continue;
      b.x += x;
      b.y += y;
      b.left = std::min(b.left, x);
      b.right = std::max(b.right, x);
      b.top = std::min(b.top, y);
      b.bottom = std::max(b.bottom, y);
      ++b.count;
    }
  if (b.count > 0) {
    b.x /= b.count;
    b.y /= b.count;
  }
  return b;
}
}  // namespace

// The properties panel turns a clip plane by its angles (about its point nearest the data: a plane
// through the ball's centre stays through it) and scales an object about its centre; a zero scale
// is refused with its message and changes nothing.
TEST(ViewerWorkflow, ThePanelTurnsAClipPlaneAndScalesTheObject) {
  TwoBallsWindow t(1600, 1000);
  ViewModel& vm = t.vm;
  MainWindow& w = t.w;
  PropertiesPanel& panel = w.properties();
  const BlueSpot whole = blueSpot(t.first);
  ASSERT_GT(whole.count, 100);
  vm.select(1);
  panel.addClipPlane(0);  // normal +x through the blue ball's centre: half of it is cut away
  w.view().renderNow();
  const BlueSpot half = blueSpot(w.view().image());
  EXPECT_GT(std::abs(half.x - whole.x), 0.1 * (whole.right - whole.left));
  EXPECT_NEAR(half.y, whole.y, 1.5);
  EXPECT_NEAR(panel.clipAzimuth().value(), 0.0, 1e-9);
  EXPECT_NEAR(panel.clipElevation().value(), 0.0, 1e-9);
  // Tilted to +z: the cut is now horizontal through the centre.
  panel.clipElevation().setValue(90.0);
  const render::ClipPlane& c = vm.object(1).clipPlanes[0];
  EXPECT_NEAR(glm::length(c.normal - dvec3(0, 0, 1)), 0.0, 1e-12);
  EXPECT_EQ(vm.undoText(), "Turn clip plane of right");
  w.view().renderNow();
  const BlueSpot tilted = blueSpot(w.view().image());
  EXPECT_GT(std::abs(tilted.y - whole.y), 0.1 * (whole.bottom - whole.top));
  EXPECT_NEAR(tilted.x, whole.x, 1.5);
  EXPECT_TRUE(w.properties().clipList().item(0)->text().startsWith("n = (")) ;
  vm.undo();
  EXPECT_NEAR(glm::length(vm.object(1).clipPlanes[0].normal - dvec3(1, 0, 0)), 0.0, 1e-12);
  EXPECT_NEAR(panel.clipElevation().value(), 0.0, 1e-9);  // the panel follows the undo
  vm.removeClipPlane(1, 0);

  // Scale z by 1.5: the ball is 1.5 times as tall on screen (+z is up from the front), centred.
  EXPECT_EQ(panel.scale(2).value(), 1.0);
  panel.scale(2).setValue(1.5);
  EXPECT_NEAR(vm.objectScale(1).z, 1.5, 1e-12);
  w.view().renderNow();
  const BlueSpot tall = blueSpot(w.view().image());
  // Edge pixels of a shaded ball: a pixel or two either side.
  EXPECT_NEAR(double(tall.bottom - tall.top), 1.5 * (whole.bottom - whole.top), 3.0);
  EXPECT_NEAR(tall.y, whole.y, 1.5);
  EXPECT_TRUE(panel.errorLabel().text().isEmpty());
  const dmat4 kept = vm.object(1).worldFromObject;
  const std::string undo = vm.undoText();
  panel.scale(0).setValue(0.0);  // refused: shown, nothing changes
  EXPECT_TRUE(panel.errorLabel().text().contains("must be finite and non-zero")) << panel.errorLabel().text().toStdString();
  EXPECT_EQ(vm.object(1).worldFromObject, kept);
  EXPECT_EQ(vm.undoText(), undo);
  EXPECT_EQ(panel.scale(0).value(), 1.0);  // the field shows the model again
  vm.undo();
  EXPECT_EQ(panel.scale(2).value(), 1.0);
  EXPECT_EQ(vm.object(1).worldFromObject, redLeftBlueRight().objects[1].worldFromObject);
}

// The moving object is the fixed one's voxels with their geometry moved by a known rigid motion:
// the registration's answer is the motion's inverse, applied as one undoable edit.
TEST(ViewerWorkflow, RegistrationRunsInTheBackgroundAndIsOneUndoStep) {
  const Volume fixedVolume = render::synth::makeGradientBlob({40, 40, 40}, dvec3(2.0));
  const dmat4 motion = registration::rigidMotion({0, 0, 1}, 6.0, dvec3(0.0), {5.0, -4.0, 3.0});
  render::Scene s;
  s.sources.push_back(render::synth::makeSource("fixed", fixedVolume));
  s.sources.push_back(render::synth::makeSource("moving", registration::withMovedGeometry(fixedVolume, motion)));
  for (int i = 0; i < 2; ++i) {
    render::VObject o;
    o.id = i == 0 ? "fixed" : "moving";
    o.source = s.sources[std::size_t(i)];
    o.transfer = render::synth::rampTransfer(50.0f, 200.0f, {1, 1, 1}, 0.2f);
    s.objects.push_back(o);
  }
  s.camera = render::synth::framingCamera(dvec3(0.0), 60.0);
  ViewModel vm(std::move(s));
  MainWindow w(vm, noScenes);
  w.show();
  bool ok = false;
  QString message;
  int done = 0;
  QObject::connect(&w, &MainWindow::registered, [&](bool o, const QString& m) {
    ok = o;
    message = m;
    ++done;
  });
  w.registerObject(1, 0);
  EXPECT_TRUE(w.registering());
  ASSERT_TRUE(waitFor([&] { return done == 1; }));
  ASSERT_TRUE(ok) << message.toStdString();
  // Points of the moving volume land where the motion took them from, within a millimetre.
  const dmat4 worldFromMoving = vm.object(1).worldFromObject;
  for (const dvec3 p : {dvec3(0.0), dvec3(20, 0, 0), dvec3(0, -20, 10), dvec3(-15, 15, -15)})
    EXPECT_LT(glm::length(transformPoint(worldFromMoving * motion, p) - p), 1.0) << p.x << "," << p.y << "," << p.z;
  EXPECT_EQ(vm.undoText(), "Register moving onto fixed");
  vm.undo();
  EXPECT_EQ(vm.object(1).worldFromObject, dmat4(1.0));
}

TEST(ViewerWorkflow, RecentFilesRememberScenesAndStudies) {
  ViewModel vm;
  const auto loader = [](const std::string&) {
    render::LoadedScene l;
    l.scene = render::synth::overlappingPair(0.0);
    return l;
  };
  {
    MainWindow w(vm, loader);
    ASSERT_TRUE(w.openScene("/scenes/a.json"));
    ASSERT_TRUE(w.openScene("/scenes/b.json"));
    ASSERT_TRUE(w.openScene("/scenes/a.json"));
    const QStringList r = w.recentFiles();
    ASSERT_GE(r.size(), 2);
    EXPECT_EQ(r[0], "/scenes/a.json");  // most recent first, each once
    EXPECT_EQ(r[1], "/scenes/b.json");
    EXPECT_EQ(r.count("/scenes/a.json"), 1);
  }
  MainWindow again(vm, loader);  // kept across sessions
  EXPECT_EQ(again.recentFiles().value(0), "/scenes/a.json");
}

int main(int argc, char** argv) {
  if (qEnvironmentVariableIsEmpty("QT_QPA_PLATFORM")) qputenv("QT_QPA_PLATFORM", "offscreen");
  QApplication a(argc, argv);
  // Settings (recent files) of the tests go to the temporary folder, never the user's.
  QSettings::setPath(QSettings::NativeFormat, QSettings::UserScope, QDir::tempPath() + "/vobj-test-settings");
  QSettings("VObjects", "vobj-viewer").clear();
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
