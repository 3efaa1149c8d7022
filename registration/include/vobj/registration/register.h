#pragma once
// Intensity-based rigid and affine registration (ITK's v4 framework, kept out of this header).
// The result is fixedFromMoving: it maps the moving volume's patient (LPS mm) coordinates onto the
// fixed volume's and becomes the moving V-Object's worldFromObject. No voxel is resampled: ITK sees
// our voxels through image views with our worldFromVoxel as origin, spacing and direction.
//
// Safe to call from a worker thread; progress and cancellation go through RegistrationParams.
#include <atomic>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "vobj/core/affine.h"
#include "vobj/core/error.h"
#include "vobj/core/volume.h"

namespace vobj::registration {

enum class Mode { Rigid, Affine };  // rigid: versor + translation (6); affine: 12 parameters
// Mattes mutual information for different modalities (CT/PET/MR), mean squares or normalised
// correlation for the same modality (two time points of a series).
enum class Metric { MattesMI, MeanSquares, Correlation };
// Auto: same FrameOfReferenceUID -> identity (optimised only when refineSameFrame), otherwise the
// centres of mass of the bodies, otherwise the geometric centres.
enum class Init { Auto, Frame, Moments, Centres };
enum class Sampling { Random, Regular };
// Stochastic: gradient descent with new metric samples every iteration and a decaying gain
// a / (A + k + 1)^alpha (Robbins-Monro, as elastix's stochastic optimisers), a fixed number of
// iterations, the result the mean of the last iterations' parameters: the optimum of the whole
// image rather than of one sample set. RegularStep: one sample set per level and ITK's
// regular-step gradient descent, which shortens its step at every reversal and stops when the
// step falls below minStepMm.
enum class Optimiser { Stochastic, RegularStep };

const char* toString(Mode m);
const char* toString(Metric m);
const char* toString(Init i);  // "auto", "frame", "moments", "centres"
const char* toString(Sampling s);
const char* toString(Optimiser o);  // "stochastic", "regular-step"

// One level of the multi-resolution pyramid: the fixed grid is shrunk by `shrink` along its finest
// axis (coarser axes less, so voxels get about isotropic) and both images are smoothed by a
// Gaussian of sigmaMm (0: none).
struct Level {
  int shrink = 1;
  double sigmaMm = 0.0;
};
// `count` levels from coarse to fine: shrink 2^(count-1) ... 1, sigma half the shrunk voxel size,
// none at the finest level.
std::vector<Level> defaultLevels(int count);

// A body mask from a threshold on physical values: voxels above it take part in the metric.
struct MaskSpec {
  bool enabled = false;
  std::optional<double> threshold;  // default: bodyThreshold() of the volume
};

struct Progress {
  int level = 0;       // 0 = coarsest
  int levelCount = 1;
  int iteration = 0;   // within the level, from 0
  int maxIterations = 0;
  double metric = 0.0;  // the metric value after this iteration (lower is better)
};

struct RegistrationParams {
  Mode mode = Mode::Rigid;
  Metric metric = Metric::MattesMI;
  Init init = Init::Auto;
  bool refineSameFrame = false;  // with Init::Auto and one Frame of Reference: optimise anyway
  std::vector<Level> levels = defaultLevels(3);
  Sampling sampling = Sampling::Random;
  // Metric samples (within the fixed mask when there is one): per iteration with the stochastic
  // optimiser, per level (and round) with the regular-step one.
  int samples = 2000;
  int histogramBins = 32;       // Mattes MI
  // Mattes MI: this fraction of the values at each end is clamped, so that the histogram's bins
  // span where most voxels are; 0: the full range (measured more accurate on PET/CT with the
  // stochastic optimiser, less with the regular-step one: docs/registration.md).
  double histogramClamp = 0.0;
  Optimiser optimiser = Optimiser::Stochastic;
  // Per level: Stochastic runs exactly this many; RegularStep at most this many per round.
  int maxIterations = 200;
  // Stochastic: the gain's stability constant A and decay exponent alpha (a is set so that the
  // first step moves a point by maxStepMm at the first level, 0.3 of it at later ones), and the
  // fraction of each level's last iterations whose parameters are averaged into its result.
  double gainA = 20.0;
  double gainAlpha = 1.0;
  double averagedFraction = 0.5;
  // The finest level is run this many times, each from the last result with a new sample set
  // (RegularStep: a quarter of the first step), and the parameters averaged: less dependence on
  // one sample set.
  int finestRounds = 1;
  double maxStepMm = 0.0;       // largest first step of a point, mm; 0: the level's largest voxel edge
  double minStepMm = 1e-3;      // RegularStep: stop when the step falls below this (mm of point motion)
  MaskSpec fixedMask, movingMask;
  int threads = 0;              // ITK work units; 0: vobj::defaultThreadCount()
  unsigned seed = 20240601;     // random sampling seed: the same run gives the same result
  // Called after every optimiser iteration; returning false cancels (RegistrationError, Cancelled).
  std::function<bool(const Progress&)> progress;
  const std::atomic<bool>* cancel = nullptr;  // set to true from another thread to cancel
};

struct Initialisation {
  Init method = Init::Auto;  // the method actually used (never Auto)
  dmat4 fixedFromMoving{1.0};
  std::string note;  // why, for the user
};

struct LevelReport {
  Level level;
  int iterations = 0;        // over all rounds
  int samples = 0;           // sample points asked of the metric
  double firstMetric = 0.0;  // after the first iteration
  double finalMetric = 0.0;
  std::string stopReason;    // ITK optimiser's stop condition
};

struct RegistrationResult {
  dmat4 fixedFromMoving{1.0};
  Initialisation init;
  bool optimised = false;     // false when the Frame of Reference shortcut returned the identity
  double finalMetric = 0.0;   // at the finest level
  std::vector<LevelReport> levels;
  double seconds = 0.0;
  // The result moves the moving volume further (from where the initialisation put it) than the
  // volume's own diagonal: a valid optimum is unlikely, check it before use.
  bool suspect = false;
  double maxDisplacementMm = 0.0;  // largest motion of a corner of the moving volume vs the init
  std::vector<std::string> warnings;
  // ITK's own transform (maps fixed to moving physical points, ITK's resampling convention) with
  // its centre, for writing an ITK transform file.
  std::string itkTransformType;       // "VersorRigid3DTransform_double_3_3" / "AffineTransform_double_3_3"
  std::vector<double> itkParameters;  // the transform's parameters
  dvec3 itkCenter{0.0};
};

// A registration that cannot give a trustworthy transform. level is -1 before the first level.
class RegistrationError : public Error {
 public:
  enum class Reason { NoOverlap, ConstantImage, TooFewSamples, Diverged, NotImproved, Cancelled };
  RegistrationError(Reason reason, std::string message, int level = -1, double lastMetric = 0.0,
                    ErrorContext context = {});
  Reason reason() const { return reason_; }
  int level() const { return level_; }
  double lastMetric() const { return lastMetric_; }  // NaN when no metric was evaluated
  const char* kind() const override { return "registration error"; }

 private:
  Reason reason_;
  int level_;
  double lastMetric_;
};
const char* toString(RegistrationError::Reason r);

// The initialisation register() would use (also for reporting it before a long run). Throws
// ArgumentError when Moments is asked and a volume has no voxel above its body threshold.
Initialisation chooseInitialisation(const Volume& fixed, const Volume& moving, const RegistrationParams& params);

// A threshold between air/background and body: -500 for CT (HU), otherwise 5 % of the way from the
// 1st to the 99th percentile of the values.
double bodyThreshold(const Volume& v);

// Registers `moving` onto `fixed`. Throws RegistrationError (reason, level, last metric) when the
// volumes do not overlap after initialisation, an image (within its mask) is constant, a mask
// leaves too few samples, the metric becomes non-finite, points leave the moving volume, the
// result is worse than the initialisation by the metric, or on cancellation; ArgumentError for bad
// parameters.
RegistrationResult registerVolumes(const Volume& fixed, const Volume& moving, const RegistrationParams& params);

// Sets r.maxDisplacementMm, the largest motion of a corner of the moving volume (voxel centres)
// from where r.init put it to where r.fixedFromMoving puts it, and, when that exceeds the volume's
// diagonal, r.suspect and a warning. registerVolumes() calls it on every optimised result.
void flagSuspect(const Volume& moving, RegistrationResult& r);

// Writes the result's ITK transform as an ITK transform file (.tfm, .txt, .mat, .h5 as ITK knows
// them); throws IoError naming the file.
void writeItkTransform(const RegistrationResult& result, const std::string& path);

}  // namespace vobj::registration
