// vobj-viewer [SCENE.json | DICOM folder, DICOMDIR, NIfTI ...] [--renderer NAME] [--size WxH]
//             [--screenshot OUT.png] [--window-screenshot OUT.png]
// The Qt6 viewer. Without a scene it shows the synthetic torso phantom. With --screenshot it
// renders the 3D view once at the given size, saves it (the pixels `vobj render` writes for the
// same scene and size) and exits; --window-screenshot saves the whole window (used by tests and docs).
#include <QApplication>
#include <QCommandLineParser>
#include <QEventLoop>
#include <QTimer>
#include <algorithm>
#include <filesystem>
#include <vector>
#include <cstdio>

#include "main_window.h"
#include "vobj/core/atomic_file.h"
#include "vobj/core/error.h"
#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/scene/scene_file.h"
#ifdef VOBJ_HAVE_SCENE_IO
#include "vobj/scene_io/file_resolver.h"
#endif

namespace {
std::string in0(const QStringList& inputs) { return inputs.isEmpty() ? "" : inputs.front().toStdString(); }
vobj::render::LoadedScene loadSceneFile(const std::string& path) {
#ifdef VOBJ_HAVE_SCENE_IO
  return vobj::scene_io::loadScene(path);
#else
  // Phantom sources only: a file source is a SceneError naming it.
  return vobj::render::loadScene(path);
#endif
}
}  // namespace

int main(int argc, char** argv) {
  QApplication app(argc, argv);
  QApplication::setApplicationName("vobj-viewer");
  QApplication::setApplicationVersion(VOBJ_VERSION);
  QCommandLineParser cli;
  cli.setApplicationDescription("VObjects viewer: direct volume rendering of scenes of intersecting volumes");
  cli.addHelpOption();
  cli.addVersionOption();
  cli.addPositionalArgument("input",
                            "Scene file (JSON, docs/scene-format.md), or DICOM folders, DICOM files, DICOMDIRs and "
                            "NIfTI files whose series are added as objects",
                            "[SCENE.json | STUDY...]");
  QCommandLineOption renderer("renderer", "Renderer: reference or segmented", "name");
  QCommandLineOption size("size", "View size in pixels", "WxH", "640x640");
  QCommandLineOption screenshot("screenshot", "Render once, save the 3D view as PNG and exit", "file");
  QCommandLineOption windowShot("window-screenshot", "Render once, save the whole window as PNG and exit", "file");
  cli.addOptions({renderer, size, screenshot, windowShot});
  cli.process(app);

  try {
    vobj::gui::ViewModel model;
    const QStringList inputs = cli.positionalArguments();
    const bool scene = inputs.size() == 1 && inputs.front().endsWith(".json", Qt::CaseInsensitive);
    if (inputs.isEmpty()) {
      model.setScene(vobj::render::synth::torsoScene());
    } else if (scene) {
      const std::string path = inputs.front().toStdString();
      vobj::render::LoadedScene loaded = loadSceneFile(path);
      model.setScene(std::move(loaded), path);
    }
    vobj::gui::MainWindow window(model, loadSceneFile);
    const QStringList wh = cli.value(size).split('x');
    const int w = wh.size() == 2 ? wh[0].toInt() : 0, h = wh.size() == 2 ? wh[1].toInt() : 0;
    if (w <= 0 || h <= 0) throw vobj::ArgumentError("--size must be WxH with positive integers");
    window.view().setFixedSize(w, h);
    if (cli.isSet(renderer)) window.view().setRenderer(cli.value(renderer).toStdString());
    // The window around a fixed-size view: room for the panels beside it.
    window.resize(w + 720, std::max(h, 420) + 340);
    window.show();
    const bool once = cli.isSet(screenshot) || cli.isSet(windowShot);
    if (once) {
      std::vector<std::filesystem::path> in;
      for (const QString& i : inputs) in.push_back(i.toStdString());
      for (const QString& out : {cli.value(screenshot), cli.value(windowShot)})
        if (!out.isEmpty()) vobj::refuseOutputOverInput(out.toStdString(), in);
    }
    if (!inputs.isEmpty() && !scene) {
      // Studies load in the background; a screenshot waits for them. Every series of more than
      // one slice is added; files that fail are reported and the rest is shown.
      QEventLoop wait;
      QObject::connect(&window, &vobj::gui::MainWindow::opened, &wait, &QEventLoop::quit);
      window.openPaths(inputs, false);
      if (once) {
        wait.exec();
        for (const QString& e : window.loadErrors()) std::fprintf(stderr, "vobj-viewer: %s\n", e.toUtf8().constData());
        if (model.objectCount() == 0) throw vobj::IoError("nothing could be loaded", vobj::ErrorContext{in0(inputs)});
        model.fitCamera();
      }
    }
    if (once) {
      app.processEvents();
      window.view().renderNow();
      if (window.view().image().isNull()) throw vobj::Error("rendering failed");
      if (cli.isSet(screenshot)) vobj::gui::saveImageFile(window.view().image(), cli.value(screenshot));
      if (cli.isSet(windowShot)) {
        // The slice views sample their planes in a worker: the picture waits for them.
        while (window.slicesBusy()) app.processEvents(QEventLoop::AllEvents, 20);
        vobj::gui::saveImageFile(window.grab().toImage(), cli.value(windowShot));
      }
      std::printf("vobj-viewer: %s (%dx%d, %s, %.0f ms)\n",
                  (cli.isSet(screenshot) ? cli.value(screenshot) : cli.value(windowShot)).toUtf8().constData(),
                  window.view().image().width(), window.view().image().height(),
                  window.view().rendererName().c_str(), window.view().lastStats().totalMs);
      return 0;
    }
    window.view().setFixedSize(QWIDGETSIZE_MAX, QWIDGETSIZE_MAX);
    window.view().setMinimumSize(64, 64);
    return app.exec();
  } catch (const vobj::Error& e) {
    std::fprintf(stderr, "vobj-viewer: %s: %s\n", e.kind(), e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vobj-viewer: error: %s\n", e.what());
    return 3;
  }
}
