// The real Qt window, run with QT_QPA_PLATFORM=offscreen (set by ctest): it renders, reacts to
// the object list, renders asynchronously after camera moves, and reports bad scene files.
#include <gtest/gtest.h>

#include <QApplication>
#include <QDockWidget>
#include <QElapsedTimer>
#include <QListWidget>
#include <QScrollArea>
#include <QScrollBar>
#include <QStatusBar>
#include <memory>

#include <QKeyEvent>
#include <QMouseEvent>
#include <filesystem>
#include <fstream>

#include "main_window.h"
#include "presentation_window.h"
#include "render_view.h"
#include "vobj/core/error.h"
#include "vobj/render/image/image_io.h"
#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/renderers/renderer.h"
#include "vobj/render/scene/scene_file.h"

using namespace vobj;
using namespace vobj::gui;

namespace {
// The application lives in main() below: a function-static QApplication would be destroyed after
// Qt's own globals at exit.
QApplication& app() { return *static_cast<QApplication*>(QCoreApplication::instance()); }

// Sum of one channel over the image (0..255 per pixel).
double channelSum(const QImage& img, int channel) {
  const QImage c = img.convertToFormat(QImage::Format_RGBA8888);
  double s = 0;
  for (int y = 0; y < c.height(); ++y) {
    const uchar* row = c.constScanLine(y);
    for (int x = 0; x < c.width(); ++x) s += row[4 * x + channel];
  }
  return s;
}

bool waitFor(const std::function<bool()>& done, int ms = 20000) {
  QElapsedTimer t;
  t.start();
  while (!done() && t.elapsed() < ms) app().processEvents(QEventLoop::AllEvents, 20);
  return done();
}
}  // namespace

// The view shows what a saved PNG holds: over a half-transparent background a half-covered
// premultiplied pixel (0.25, 0, 0, 0.5) composites to C = (0.25, 0, 0.25), A = 0.75, shown
// straight as C / A = (1/3, 0, 1/3) with alpha 0.75, in a straight-alpha QImage format.
TEST(ViewerWindow, ViewPixelsAreThePngsStraightRgba) {
  render::Image img(2, 1);
  img.at(0, 0) = {0.25f, 0.0f, 0.0f, 0.5f};
  img.at(1, 0) = {0.0f, 0.0f, 0.0f, 0.0f};
  const glm::vec4 bg{0.0f, 0.0f, 1.0f, 0.5f};
  const QImage q = toQImage(img, bg);
  EXPECT_EQ(q.format(), QImage::Format_RGBA8888);
  const QColor c = q.pixelColor(0, 0);
  EXPECT_EQ(c.red(), 85);
  EXPECT_EQ(c.green(), 0);
  EXPECT_EQ(c.blue(), 85);
  EXPECT_EQ(c.alpha(), 191);
  EXPECT_EQ(q.pixelColor(1, 0), QColor(0, 0, 255, 128));  // the background alone
  const render::Rgba8Image png = render::toRgba8(img, bg);
  for (int x = 0; x < 2; ++x) {
    const QColor v = q.pixelColor(x, 0);
    const std::uint8_t* p = png.at(x, 0);
    EXPECT_EQ(v, QColor(p[0], p[1], p[2], p[3])) << x;
  }
}

TEST(ViewerWindow, RendersAndFollowsTheObjectList) {
  app();
  // Object 0 pure red, object 1 pure blue, no specular highlight: blue comes from object 1 only.
  render::Scene scene = render::synth::overlappingPair(0.25);
  scene.objects[0].transfer = render::synth::rampTransfer(40.0f, 160.0f, {1, 0, 0}, 0.15f);
  scene.objects[1].transfer = render::synth::rampTransfer(40.0f, 160.0f, {0, 0, 1}, 0.15f);
  for (auto& o : scene.objects) o.material.specular = 0.0f;
  ViewModel vm(scene);
  MainWindow w(vm, [](const std::string& p) -> render::LoadedScene { throw IoError("cannot open", {p, "", ""}); });
  w.resize(500, 400);
  w.show();
  app().processEvents();
  w.view().renderNow();
  const QImage both = w.view().image();
  ASSERT_FALSE(both.isNull());
  EXPECT_EQ(both.size(), w.view().size());
  const double blueBoth = channelSum(both, 2), redBoth = channelSum(both, 0);
  EXPECT_GT(blueBoth, 0.0);
  EXPECT_GT(redBoth, 0.0);

  ASSERT_EQ(w.objectList().count(), 2);
  w.objectList().item(1)->setCheckState(Qt::Unchecked);  // as a user click does
  EXPECT_FALSE(vm.scene().objects[1].visible);
  w.view().renderNow();
  // Hiding the blue object removes all blue; red stays.
  EXPECT_EQ(channelSum(w.view().image(), 2), 0.0);
  EXPECT_GT(channelSum(w.view().image(), 0), 0.5 * redBoth);

  vm.undo();
  EXPECT_EQ(w.objectList().item(1)->checkState(), Qt::Checked);
}

// The properties panel scrolls down, never sideways: at the dock's default width every field and
// button of the panel fits, with or without a selected object (a sideways scroll bar would hide
// the ends of the transfer-function and clip-plane rows).
TEST(ViewerWindow, ThePropertiesPanelFitsItsDockWidth) {
  app();
  ViewModel vm(render::synth::overlappingPair(0.25));
  MainWindow w(vm, [](const std::string& p) -> render::LoadedScene {
    throw IoError("cannot open", {p, "", ""});
  });
  w.resize(900, 700);
  w.show();
  app().processEvents();
  auto* dock = w.findChild<QDockWidget*>("propertiesDock");
  ASSERT_NE(dock, nullptr);
  auto* scroll = qobject_cast<QScrollArea*>(dock->widget());
  ASSERT_NE(scroll, nullptr);
  ASSERT_NE(scroll->widget(), nullptr);
  EXPECT_FALSE(scroll->horizontalScrollBar()->isVisible());
  EXPECT_GE(scroll->viewport()->width(), scroll->widget()->minimumSizeHint().width());
  w.objectList().setCurrentRow(0);  // a selected object fills the panel
  app().processEvents();
  EXPECT_GE(scroll->viewport()->width(), scroll->widget()->minimumSizeHint().width());
}

TEST(ViewerWindow, CameraMovesRenderAsynchronously) {
  app();
  ViewModel vm(render::synth::overlappingPair(0.0));
  MainWindow w(vm, [](const std::string& p) -> render::LoadedScene { throw IoError("cannot open", {p, "", ""}); });
  w.resize(300, 300);
  w.show();
  w.view().renderNow();
  const QImage before = w.view().image();
  int frames = 0;
  QObject::connect(&w.view(), &RenderView::frameShown, [&](double, bool) { ++frames; });
  vm.orbit(90.0, 0.0);  // look along x: the two balls now overlap on screen
  ASSERT_TRUE(waitFor([&] { return frames > 0; })) << "no frame after a camera move";
  EXPECT_NE(w.view().image(), before);
}

// The view keeps one renderer: a camera move or a moved object rebuilds no visibility (the
// segmented renderer's cache holds it; a new renderer per frame rebuilt it for every object on
// every frame, 6-8 ms per object on a 512x512x135 CT).
TEST(ViewerWindow, CameraMovesReuseTheRenderersVisibility) {
  app();
  ViewModel vm(render::synth::overlappingPair(0.25));
  MainWindow w(vm, [](const std::string& p) -> render::LoadedScene { throw IoError("cannot open", {p, "", ""}); });
  w.resize(200, 200);
  w.show();
  w.view().setRenderer("segmented");
  const auto builds = [&] {
    for (const auto& [name, value] : w.view().lastStats().counters)
      if (name == "visibility_builds") return value;
    ADD_FAILURE() << "no visibility_builds counter";
    return -1.0;
  };
  w.view().renderNow();
  EXPECT_EQ(builds(), 2.0);  // one per object on the first frame
  vm.orbit(30.0, 10.0);
  w.view().renderNow();
  EXPECT_EQ(builds(), 0.0);
  vm.translateObject(0, {5.0, 0.0, 0.0});
  w.view().renderNow();
  EXPECT_EQ(builds(), 0.0);
}

namespace {
double statsCounter(const render::RenderStats& s, const std::string& name) {
  for (const auto& [k, v] : s.counters)
    if (k == name) return v;
  return 0.0;
}

// The left button's press, a drag's move (the button held) or its release at `at`, as the mouse sends them.
void mouse(RenderView& v, QEvent::Type type, QPoint at) {
  const Qt::MouseButton button = type == QEvent::MouseMove ? Qt::NoButton : Qt::LeftButton;
  const Qt::MouseButtons held = type == QEvent::MouseButtonRelease ? Qt::NoButton : Qt::LeftButton;
  QMouseEvent e(type, QPointF(at), v.mapToGlobal(QPointF(at)), button, held, Qt::NoModifier);
  QApplication::sendEvent(&v, &e);
}
void dragTo(RenderView& v, QPoint to) { mouse(v, QEvent::MouseMove, to); }
// Runs the event loop for `ms`.
void spin(int ms) {
  QElapsedTimer t;
  t.start();
  while (t.elapsed() < ms) app().processEvents(QEventLoop::AllEvents, 10);
}

// Runs the event loop until the view has shown or dropped no frame for 300 ms (frames requested by
// showing and resizing the window are over).
void settle(RenderView& v) {
  int frames = 0;
  const auto a = QObject::connect(&v, &RenderView::frameShown, [&](double, bool) { ++frames; });
  const auto b = QObject::connect(&v, &RenderView::frameCancelled, [&] { ++frames; });
  for (int before = -1; before != frames;) {
    before = frames;
    spin(300);
  }
  QObject::disconnect(a);
  QObject::disconnect(b);
}

struct Shown {
  bool interactive = false;
  std::uint64_t rays = 0;
  double pixelSize = 0.0;  // lod_pixel_size of the frame (0: a full frame has none)
};
}  // namespace

// While the camera is dragged the view renders the scene's interaction level of detail: a quarter
// of the rays in each direction at pixel size 4 (render/renderers/level_of_detail.h), shown at the view's
// size; the release brings one full frame, which is the renderer's frame of the final camera.
TEST(ViewerWindow, DragRendersCoarseFramesThenOneFullFrame) {
  app();
  render::Scene scene = render::synth::overlappingPair(0.25);
  scene.render.interaction = {4, 2.0};
  ViewModel vm(scene);
  MainWindow w(vm, [](const std::string& p) -> render::LoadedScene { throw IoError("cannot open", {p, "", ""}); });
  w.resize(420, 360);
  w.show();
  RenderView& v = w.view();
  v.setIdleDelayMs(600000);  // the camera never rests long enough here: the release alone refines
  v.renderNow();
  settle(v);
  std::vector<Shown> shown;
  QObject::connect(&v, &RenderView::frameShown, [&](double, bool interactive) {
    shown.push_back({interactive, v.lastStats().rays, statsCounter(v.lastStats(), "lod_pixel_size")});
    EXPECT_EQ(v.image().size(), v.size());
  });
  const QPoint c = v.rect().center();
  mouse(v, QEvent::MouseButtonPress, c);
  for (std::size_t i = 1; i <= 4; ++i) {
    dragTo(v, c + QPoint(int(10 * i), 0));
    ASSERT_TRUE(waitFor([&] { return shown.size() >= i; })) << "no frame while dragging";
  }
  mouse(v, QEvent::MouseButtonRelease, c + QPoint(40, 0));
  ASSERT_TRUE(waitFor([&] { return !shown.empty() && !shown.back().interactive; })) << "no full frame";
  spin(300);  // nothing else follows
  ASSERT_GE(shown.size(), 5u);
  const std::uint64_t w4 = std::uint64_t((v.width() + 3) / 4), h4 = std::uint64_t((v.height() + 3) / 4);
  for (std::size_t i = 0; i + 1 < shown.size(); ++i) {
    EXPECT_TRUE(shown[i].interactive) << i;
    EXPECT_EQ(shown[i].rays, w4 * h4) << i;
    EXPECT_EQ(shown[i].pixelSize, 4.0) << i;
  }
  EXPECT_FALSE(shown.back().interactive);
  EXPECT_EQ(shown.back().rays, std::uint64_t(v.width()) * std::uint64_t(v.height()));
  const QImage full = v.image();
  v.renderNow();  // the same camera, rendered on this thread
  EXPECT_EQ(v.image(), full);
}

// The camera is saved with the scene: an orbit drag in the view makes the document dirty (closing
// asks to save) and is one undo step however many mouse moves it took; Undo returns to the view.
TEST(ViewerWindow, AnOrbitDragIsOneUndoStepAndMakesTheDocumentDirty) {
  app();
  ViewModel vm(render::synth::overlappingPair(0.25));
  MainWindow w(vm, [](const std::string& p) -> render::LoadedScene { throw IoError("cannot open", {p, "", ""}); });
  w.resize(300, 300);
  w.show();
  RenderView& v = w.view();
  settle(v);
  EXPECT_FALSE(vm.dirty());
  EXPECT_FALSE(w.windowTitle().contains('*'));
  const render::Camera before = vm.scene().camera;
  const QPoint c = v.rect().center();
  for (int drag = 0; drag < 2; ++drag) {
    mouse(v, QEvent::MouseButtonPress, c);
    for (int i = 1; i <= 5; ++i) dragTo(v, c + QPoint(8 * i, 0));
    mouse(v, QEvent::MouseButtonRelease, c + QPoint(40, 0));
  }
  EXPECT_TRUE(vm.dirty());
  EXPECT_TRUE(w.windowTitle().contains('*')) << w.windowTitle().toStdString();
  EXPECT_EQ(vm.undoText(), "Orbit");
  EXPECT_NE(vm.scene().camera.position, before.position);
  vm.undo();
  EXPECT_TRUE(vm.canUndo());  // the first drag
  vm.undo();
  EXPECT_FALSE(vm.canUndo());
  EXPECT_FALSE(vm.dirty());
  EXPECT_EQ(vm.scene().camera.position, before.position);
  settle(v);
}

// A camera that rests while the button is still held gets its full frame after the idle delay;
// the release then renders nothing more (that frame is already shown).
TEST(ViewerWindow, ARestingCameraRefinesToAFullFrame) {
  app();
  ViewModel vm(render::synth::overlappingPair(0.25));
  MainWindow w(vm, [](const std::string& p) -> render::LoadedScene { throw IoError("cannot open", {p, "", ""}); });
  w.resize(300, 300);
  w.show();
  RenderView& v = w.view();
  v.setIdleDelayMs(50);
  v.renderNow();
  settle(v);
  std::vector<Shown> shown;
  QObject::connect(&v, &RenderView::frameShown, [&](double, bool interactive) { shown.push_back({interactive}); });
  const QPoint c = v.rect().center();
  mouse(v, QEvent::MouseButtonPress, c);
  dragTo(v, c + QPoint(20, 5));
  ASSERT_TRUE(waitFor([&] { return !shown.empty() && !shown.back().interactive; })) << "no full frame at rest";
  EXPECT_TRUE(shown.front().interactive);
  const std::size_t before = shown.size();
  mouse(v, QEvent::MouseButtonRelease, c + QPoint(20, 5));
  spin(300);
  EXPECT_EQ(shown.size(), before);
}

// A full frame still running when the camera moves again is given up (frameCancelled) and the
// moved camera's level-of-detail frame follows at once. The full frame here, at a 10 um step, takes
// seconds (tens under the sanitizers); the cancelled one stops at its next screen tile.
TEST(ViewerWindow, MovingTheCameraCancelsARunningFullFrame) {
  app();
  render::Scene scene = render::synth::overlappingPair(0.25);
  scene.render.stepMm = 0.01;
  scene.render.interaction = {8, 16.0};
  ViewModel vm(scene);
  MainWindow w(vm, [](const std::string& p) -> render::LoadedScene { throw IoError("cannot open", {p, "", ""}); });
  w.resize(300, 300);
  w.show();
  RenderView& v = w.view();
  v.setIdleDelayMs(600000);
  app().processEvents();
  spin(200);  // let the window's first (full) frame start, and cancel it like any other
  int cancelled = 0;
  std::vector<Shown> shown;
  QObject::connect(&v, &RenderView::frameCancelled, [&] { ++cancelled; });
  QObject::connect(&v, &RenderView::frameShown, [&](double, bool interactive) { shown.push_back({interactive}); });
  vm.orbit(10.0, 0.0);  // not a drag: a full frame
  const QPoint c = v.rect().center();
  mouse(v, QEvent::MouseButtonPress, c);
  dragTo(v, c + QPoint(15, 0));
  ASSERT_TRUE(waitFor([&] { return !shown.empty(); }, 60000)) << "the moved camera's frame waited";
  EXPECT_GE(cancelled, 1);
  EXPECT_TRUE(shown.front().interactive);
  EXPECT_EQ(shown.size(), 1u);
}

TEST(ViewerWindow, BadSceneFileIsReportedNotFatal) {
  app();
  ViewModel vm(render::synth::overlappingPair(0.0));
  MainWindow w(vm, [](const std::string& p) -> render::LoadedScene { throw IoError("cannot open", {p, "", ""}); });
  EXPECT_FALSE(w.openScene("/nonexistent/scene.json"));
  EXPECT_TRUE(w.statusBar()->currentMessage().contains("/nonexistent/scene.json"));
  EXPECT_EQ(vm.objectCount(), 2);  // the scene shown before is kept
}

// View > Play presentation: the scene's bookmarks played in a window of their own. A frame at t
// is exactly what the renderer gives for the presentation's scene at t (the scene's image size);
// Right goes on to the next step, Space pauses, Escape closes; a scene without one says so.
TEST(ViewerWindow, PlaysThePresentationFullScreen) {
  app();
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "vobj_viewer_presentation";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "tour.json") << R"({
    "version": 1,
    "sources": [{"id": "ball", "phantom": {"generator": "ball", "dims": [24, 24, 24]}}],
    "objects": [{"id": "a", "source": "ball", "transfer": [[0, 1, 0, 0, 0], [200, 1, 0.5, 0, 0.5]]}],
    "camera": {"position": [0, -150, 0], "target": [0, 0, 0]},
    "render": {"width": 40, "height": 30, "step_mm": 1},
    "bookmarks": [
      {"name": "front", "camera": {"position": [0, -150, 0], "target": [0, 0, 0]}},
      {"name": "cut", "camera": {"position": [150, 0, 0], "target": [0, 0, 0]},
       "objects": {"a": {"opacity": 0.5, "clip_planes": [{"normal": [0, 0, 1], "offset": 0}]}}}
    ],
    "presentation": {"steps": [{"bookmark": "front", "hold": 30}, {"bookmark": "cut", "transition": 1, "hold": 30}]},
    "animation": {"tracks": [{"property": "orbit_degrees", "keys": [{"time": 0, "value": 0}, {"time": 1, "value": 90}]}]}
  })";
  ViewModel vm;
  MainWindow w(vm, [](const std::string& p) { return render::loadScene(p); });
  EXPECT_FALSE(w.playPresentation(false));  // the default scene has none
  ASSERT_TRUE(w.openScene(QString::fromStdString((dir / "tour.json").string())));
  ASSERT_EQ(vm.presentation().steps.size(), 2u);  // the viewer keeps what the file has, to save it
  EXPECT_EQ(vm.animation().tracks.size(), 1u);
  ASSERT_TRUE(w.playPresentation(true));
  PresentationWindow* p = w.presentationWindow();
  ASSERT_NE(p, nullptr);
  app().processEvents();
  EXPECT_TRUE(p->isFullScreen());
  EXPECT_TRUE(p->playing());
  EXPECT_EQ(p->step(), 0);
  const auto renderer = render::makeRenderer(render::rendererNames().front());
  for (const double t : {0.0, 30.5, 31.5}) {
    p->showAt(t);
    const render::Scene s = render::presentationAt(vm.scene(), vm.presentation(), t);
    EXPECT_EQ(p->image(), toQImage(renderer->render(s), s.background)) << t;
  }
  const QImage cut = p->image();
  p->showAt(0.0);
  EXPECT_NE(p->image(), cut);  // the tour changes the picture
  QKeyEvent right(QEvent::KeyPress, Qt::Key_Right, Qt::NoModifier);
  QCoreApplication::sendEvent(p, &right);
  EXPECT_EQ(p->step(), 1);
  EXPECT_GE(p->time(), vm.presentation().stepStart(1));
  QKeyEvent space(QEvent::KeyPress, Qt::Key_Space, Qt::NoModifier);
  QCoreApplication::sendEvent(p, &space);
  EXPECT_FALSE(p->playing());
  QKeyEvent left(QEvent::KeyPress, Qt::Key_Left, Qt::NoModifier);
  QCoreApplication::sendEvent(p, &left);
  EXPECT_EQ(p->step(), 0);
  EXPECT_EQ(p->time(), 0.0);  // "front" as its step holds it (a first step has no transition)
  QKeyEvent escape(QEvent::KeyPress, Qt::Key_Escape, Qt::NoModifier);
  QCoreApplication::sendEvent(p, &escape);
  app().processEvents();
  EXPECT_FALSE(p->isVisible());
}

int main(int argc, char** argv) {
  if (qEnvironmentVariableIsEmpty("QT_QPA_PLATFORM")) qputenv("QT_QPA_PLATFORM", "offscreen");
  QApplication a(argc, argv);
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
