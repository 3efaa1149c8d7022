// `vobj convert INPUT [--series UID] [--stack K] [--time T] [--allow-ambiguous] -o OUT.nii[.gz]`:
// loads a DICOM folder/file or a NIfTI file with vobj::io::load and writes it as NIfTI, with a
// dcm2niix-style JSON sidecar beside it (OUT.json) for DICOM input, so results can be compared
// with other converters (dcm2niix, nibabel). A series of several volumes becomes 4D unless --time
// picks one.
#ifdef VOBJ_HAVE_IO
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "command.h"
#include "vobj/core/atomic_file.h"
#include "vobj/core/error.h"
#include "vobj/io/bids.h"
#include "vobj/io/load.h"
#include "vobj/io/nifti.h"

namespace {

struct Opts {
  std::string input, output, series;
  std::optional<int> time, stack;
  bool nifti2 = false, allowAmbiguous = false;
};

int run(const Opts& o) {
  vobj::refuseOutputOverInput(o.output, {o.input});
  const bool dicom = !vobj::io::isNiftiPath(o.input);
  if (dicom) vobj::refuseOutputOverInput(vobj::io::sidecarPath(o.output), {o.input});
  vobj::io::LoadRequest request;
  request.seriesUid = o.series;
  request.timeIndex = o.time;
  request.stack = o.stack;
  request.allowAmbiguous = o.allowAmbiguous;
  const std::vector<vobj::Volume> volumes = vobj::io::load(o.input, request);
  if (volumes.empty()) throw vobj::IoError("nothing to convert", vobj::ErrorContext{o.input, "", ""});
  vobj::io::NiftiWriteOptions options;
  options.version = o.nifti2 ? 2 : 1;
  vobj::io::writeNifti(volumes, o.output, options);
  const vobj::Volume& v = volumes.front();
  if (dicom) vobj::io::writeBidsSidecar(volumes, vobj::io::sidecarPath(o.output));
  const vobj::dvec3 sp = v.spacing();
  std::printf("convert: %s -> %s: %dx%dx%d x %zu, %s, spacing %.4g x %.4g x %.4g mm\n", o.input.c_str(),
              o.output.c_str(), v.dims().x, v.dims().y, v.dims().z, volumes.size(), vobj::toString(v.type()),
              sp.x, sp.y, sp.z);
  if (volumes.size() > 1 && !v.metadata.timeMeaning.empty())
    std::printf("convert: 4th dimension: %s (told apart by %s)\n", v.metadata.timeMeaning.c_str(), v.metadata.timeKey.c_str());
  if (dicom) std::printf("convert: sidecar %s\n", vobj::io::sidecarPath(o.output).string().c_str());
  for (const auto& w : v.metadata.warnings) std::printf("convert: warning: %s\n", w.c_str());
  return 0;
}

vobj::cli::Registrar reg{
    "convert", "Write a loaded volume (DICOM or NIfTI) as NIfTI", [](CLI::App& sub) {
      auto o = std::make_shared<Opts>();
      sub.add_option("input", o->input, "DICOM file or folder, or NIfTI file")->required();
      sub.add_option("--series", o->series, "SeriesInstanceUID to convert when there are several");
      sub.add_option("--time", o->time, "Time point index (default: all, written as 4D)")
          ->check(CLI::NonNegativeNumber);
      sub.add_option("--stack", o->stack, "Stack of a series with several (other orientation or size; default: the largest)")
          ->check(CLI::NonNegativeNumber);
      sub.add_flag("--allow-ambiguous", o->allowAmbiguous,
                   "Repeated slice positions no key tells apart: keep one frame per position (with a warning) instead of an error");
      sub.add_option("-o,--output", o->output, "Output .nii, .nii.gz or .hdr")->required();
      sub.add_flag("--nifti2", o->nifti2, "Write NIfTI-2 (double-precision geometry)");
      return [o] { return run(*o); };
    }};

}  // namespace
#endif
