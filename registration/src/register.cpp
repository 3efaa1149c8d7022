// registerVolumes(): ITK's v4 registration framework on views of our voxels. Every ITK template of
// registration/ is instantiated in this file (they take minutes to compile on two cores).
//
// Conventions: ITK's registration transform maps fixed (virtual) physical points to moving ones,
// movingFromFixed; we return its inverse, fixedFromMoving. Both live in patient LPS mm, which is
// also ITK's physical space, so no axis flip is involved.
#include <itkAffineTransform.h>
#include <itkCommand.h>
#include <itkCorrelationImageToImageMetricv4.h>
#include <itkGradientDescentOptimizerv4.h>
#include <itkImage.h>
#include <itkImageMaskSpatialObject.h>
#include <itkImageRegistrationMethodv4.h>
#include <itkImportImageContainer.h>
#include <itkMattesMutualInformationImageToImageMetricv4.h>
#include <itkMeanSquaresImageToImageMetricv4.h>
#include <itkMultiThreaderBase.h>
#include <itkRegistrationParameterScalesFromPhysicalShift.h>
#include <itkRegularStepGradientDescentOptimizerv4.h>
#include <itkTransformFileReader.h>
#include <itkTransformFileWriter.h>
#include <itkVersorRigid3DTransform.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <sstream>

#include "vobj/core/atomic_file.h"
#include "vobj/core/parallel.h"
#include "vobj/registration/register.h"

namespace vobj::registration {
namespace {

constexpr unsigned kDim = 3;
template <class T>
using Img = itk::Image<T, kDim>;
using MaskImage = Img<unsigned char>;
using MaskObject = itk::ImageMaskSpatialObject<kDim>;
using RigidTransform = itk::VersorRigid3DTransform<double>;
using AffineTransform = itk::AffineTransform<double, kDim>;
using MatrixTransform = itk::MatrixOffsetTransformBase<double, kDim, kDim>;

// Fewer valid samples than this make a metric value noise: refused before and during a run.
constexpr int kMinSamples = 200;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Origin, spacing and direction of an ITK image from worldFromVoxel = [direction * spacing | origin].
// The direction columns are normalised but not orthogonalised: ITK takes any invertible direction
// matrix, so sheared (gantry tilt) and oblique grids keep their exact geometry.
template <class TImage>
void setGeometry(TImage* img, const dmat4& worldFromVoxel) {
  typename TImage::PointType origin;
  typename TImage::SpacingType spacing;
  typename TImage::DirectionType direction;
  for (unsigned c = 0; c < kDim; ++c) {
    const dvec3 col(worldFromVoxel[int(c)]);
    spacing[c] = glm::length(col);
    origin[c] = worldFromVoxel[3][int(c)];
    for (unsigned r = 0; r < kDim; ++r) direction(r, c) = col[int(r)] / spacing[c];
  }
  img->SetOrigin(origin);
  img->SetSpacing(spacing);
  img->SetDirection(direction);
}

template <class T>
typename Img<T>::Pointer imageView(const Volume& v, const T* data) {
  auto img = Img<T>::New();
  typename Img<T>::RegionType region;
  typename Img<T>::SizeType size;
  for (unsigned d = 0; d < kDim; ++d) size[d] = itk::SizeValueType(v.dims()[int(d)]);
  region.SetSize(size);
  img->SetRegions(region);
  setGeometry(img.GetPointer(), v.worldFromVoxel());
  auto container = itk::ImportImageContainer<itk::SizeValueType, T>::New();
  // ITK only reads the images of a registration; the container does not own (or free) our voxels.
  container->SetImportPointer(const_cast<T*>(data), itk::SizeValueType(v.voxelCount()), false);
  img->SetPixelContainer(container);
  return img;
}

bool allFinite(const Volume& v) {
  if (v.type() != VoxelType::Float32) return true;
  const auto s = v.voxels<float>();
  std::vector<char> bad(std::size_t(v.dims().z), 0);
  const std::int64_t slice = std::int64_t(v.dims().x) * v.dims().y;
  parallelFor(0, v.dims().z, [&](std::int64_t k) {
    for (std::int64_t i = k * slice; i < (k + 1) * slice; ++i)
      if (!std::isfinite(s[std::size_t(i)])) {
        bad[std::size_t(k)] = 1;
        return;
      }
  });
  return std::find(bad.begin(), bad.end(), 1) == bad.end();
}

// Block averages of f voxels per axis as float physical values (an incomplete block at the far
// edge is dropped); the new voxel centre is the block's centre. Non-finite voxels are left out of
// their block; a block without a finite voxel takes `fill`. ITK's own pyramid smooths the full
// images at every level (seconds for a CT); averaging first and smoothing the small image costs a
// single pass.
Volume blockAverage(const Volume& v, glm::ivec3 f, double fill) {
  const glm::ivec3 n = glm::max(v.dims() / f, glm::ivec3(1));
  f = glm::min(f, v.dims());
  const dmat4 w = v.worldFromVoxel() * translation(0.5 * dvec3(f - glm::ivec3(1))) * scaling(dvec3(f));
  Volume out(n, VoxelType::Float32, w, VoxelInit::Uninitialized);
  out.metadata = v.metadata;
  auto dst = out.voxels<float>();
  const double slope = v.rescaleSlope, intercept = v.rescaleIntercept;
  visitVoxelType(v.type(), [&](auto tag) {
    using T = decltype(tag);
    const auto src = v.voxels<T>();
    parallelFor(0, n.z, [&](std::int64_t K) {
      std::vector<double> sum(std::size_t(n.x));
      std::vector<int> count(std::size_t(n.x));
      for (int J = 0; J < n.y; ++J) {
        std::fill(sum.begin(), sum.end(), 0.0);
        std::fill(count.begin(), count.end(), 0);
        for (int k = int(K) * f.z; k < int(K + 1) * f.z; ++k)
          for (int j = J * f.y; j < (J + 1) * f.y; ++j) {
            const T* row = src.data() + v.index(0, j, k);
            for (int i = 0; i < n.x * f.x; ++i) {
              const double x = double(row[i]);
              if (std::isfinite(x)) {
                sum[std::size_t(i / f.x)] += x;
                ++count[std::size_t(i / f.x)];
              }
            }
          }
        for (int I = 0; I < n.x; ++I) {
          const int c = count[std::size_t(I)];
          dst[out.index(I, J, int(K))] = float(c ? sum[std::size_t(I)] / c * slope + intercept : fill);
        }
      }
    });
    return 0;
  });
  return out;
}

// Body mask as an ITK mask object, plus its voxel count.
struct Mask {
  std::vector<unsigned char> voxels;
  MaskImage::Pointer image;
  MaskObject::Pointer object;
  std::int64_t count = 0;
};

std::unique_ptr<Mask> makeMask(const Volume& v, double threshold) {
  auto m = std::make_unique<Mask>();
  m->voxels.assign(std::size_t(v.voxelCount()), 0);
  const glm::ivec3 n = v.dims();
  std::vector<std::int64_t> perSlice(std::size_t(n.z), 0);
  parallelFor(0, n.z, [&](std::int64_t k) {
    std::int64_t c = 0;
    for (int j = 0; j < n.y; ++j)
      for (int i = 0; i < n.x; ++i) {
        const bool in = v.value(i, j, int(k)) > threshold;  // NaN is outside
        m->voxels[v.index(i, j, int(k))] = in ? 1 : 0;
        c += in;
      }
    perSlice[std::size_t(k)] = c;
  });
  for (auto c : perSlice) m->count += c;
  m->image = imageView<unsigned char>(v, m->voxels.data());
  m->object = MaskObject::New();
  m->object->SetImage(m->image);
  m->object->Update();
  return m;
}

// Metric samples on the fixed level grid, inside the mask when there is one, in fixed world mm:
// voxels drawn at random or on a regular lattice, each moved by a random offset within its voxel
// (in index space, so oblique grids stay exact) so no two levels or lattices alias.
std::vector<dvec3> samplePoints(const Volume& fixed, const Mask* mask, int count, Sampling sampling, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.5, 0.5);
  const glm::ivec3 n = fixed.dims();
  std::vector<dvec3> pts;
  pts.reserve(std::size_t(count));
  const auto add = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    if (mask && !mask->voxels[fixed.index(int(i), int(j), int(k))]) return;
    const dvec3 ijk(double(i) + jitter(rng), double(j) + jitter(rng), double(k) + jitter(rng));
    pts.push_back(fixed.worldPosition(glm::clamp(ijk, dvec3(0.0), dvec3(n - glm::ivec3(1)))));
  };
  if (sampling == Sampling::Regular) {
    const double candidates = mask ? double(mask->count) : double(fixed.voxelCount());
    const int stride = std::max(1, int(std::floor(std::cbrt(candidates / double(count)))));
    for (std::int64_t k = stride / 2; k < n.z; k += stride)
      for (std::int64_t j = stride / 2; j < n.y; j += stride)
        for (std::int64_t i = stride / 2; i < n.x; i += stride) add(i, j, k);
    return pts;
  }
  std::uniform_int_distribution<std::int64_t> pick(0, fixed.voxelCount() - 1);
  // Bounded attempts: a mask of a few voxels ends with a short list, reported by the caller.
  for (std::int64_t attempt = 0; attempt < std::int64_t(count) * 200 && int(pts.size()) < count; ++attempt) {
    const std::int64_t idx = pick(rng);
    add(idx % n.x, (idx / n.x) % n.y, idx / (std::int64_t(n.x) * n.y));
  }
  return pts;
}

template <class PointSet>
typename PointSet::Pointer toPointSet(const std::vector<dvec3>& points) {
  auto set = PointSet::New();
  for (std::size_t i = 0; i < points.size(); ++i) {
    typename PointSet::PointType q;
    for (unsigned d = 0; d < 3; ++d) q[d] = points[i][int(d)];
    set->SetPoint(i, q);
  }
  return set;
}

bool insideGrid(const Volume& v, const dvec3& world) {
  const dvec3 c = transformPoint(v.voxelFromWorld(), world);
  for (int d = 0; d < 3; ++d)
    if (!(c[d] >= 0.0 && c[d] <= double(v.dims()[d] - 1))) return false;
  return true;
}

dmat4 toGlm(const MatrixTransform& t) {
  dmat4 m(1.0);
  const auto& a = t.GetMatrix();
  const auto& o = t.GetOffset();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m[c][r] = a(unsigned(r), unsigned(c));
    m[3][r] = o[unsigned(r)];
  }
  return m;
}

// A transform of the chosen mode equal to movingFromFixed, parameterised about `center`.
MatrixTransform::Pointer makeTransform(Mode mode, const dmat4& movingFromFixed, const dvec3& center) {
  itk::Matrix<double, 3, 3> a;
  for (unsigned r = 0; r < 3; ++r)
    for (unsigned c = 0; c < 3; ++c) a(r, c) = movingFromFixed[int(c)][int(r)];
  itk::Point<double, 3> ctr;
  for (unsigned d = 0; d < 3; ++d) ctr[d] = center[int(d)];
  // y = A x + b = A (x - c) + c + t  =>  t = A c + b - c
  const dvec3 t = dvec3(movingFromFixed * glm::dvec4(center, 1.0)) - center;
  itk::Vector<double, 3> tv;
  for (unsigned d = 0; d < 3; ++d) tv[d] = t[int(d)];
  if (mode == Mode::Rigid) {
    auto r = RigidTransform::New();
    r->SetCenter(ctr);
    r->SetMatrix(a, 1e-6);  // the initialisations are translations: A is a rotation
    r->SetTranslation(tv);
    return MatrixTransform::Pointer(r.GetPointer());
  }
  auto f = AffineTransform::New();
  f->SetCenter(ctr);
  f->SetMatrix(a);
  f->SetTranslation(tv);
  return MatrixTransform::Pointer(f.GetPointer());
}

// Calls a function on an ITK event.
class LambdaCommand : public itk::Command {
 public:
  using Self = LambdaCommand;
  using Pointer = itk::SmartPointer<Self>;
  itkNewMacro(Self)
  std::function<void(const itk::EventObject&)> fn;
  void Execute(itk::Object*, const itk::EventObject& e) override { fn(e); }
  void Execute(const itk::Object*, const itk::EventObject& e) override { fn(e); }
};

// Stochastic gradient descent: each iteration's gradient comes from a new sample set (drawn by the
// caller's iteration observer), and the step is gain_k * gradient with the decaying gain
// a / (A + k + 1)^alpha of Robbins and Monro, which lets the iterates settle although no two
// gradients agree. a is set from the first gradient so that the first step moves a point by
// maxStepMm (the scales estimator's physical shift), as elastix's automatic parameter estimation
// does; no step moves a point further than maxStepMm times the gain's decay, so a gradient far
// larger than the first cannot throw the volume away. (elastix's adaptive variant, whose time
// advances only while successive gradients disagree, measured less accurate here:
// docs/registration.md, "Accuracy and speed".) No convergence test: a noisy metric value says nothing about
// convergence.
class StochasticDescent : public itk::GradientDescentOptimizerv4Template<double> {
 public:
  using Self = StochasticDescent;
  using Pointer = itk::SmartPointer<Self>;
  itkNewMacro(Self)
  double maxStepMm = 1.0, A = 20.0, alpha = 1.0;

 protected:
  StochasticDescent() { m_UseConvergenceMonitoring = false; }
  void AdvanceOneStep() override {
    ModifyGradientByScales();
    const double shift = m_ScalesEstimator ? m_ScalesEstimator->EstimateStepScale(m_Gradient) : 0.0;
    if (m_CurrentIteration == 0) a_ = shift > 1e-300 ? maxStepMm / shift : 1.0;
    const double decay = std::pow((A + 1.0) / (A + double(m_CurrentIteration) + 1.0), alpha);
    m_LearningRate = a_ * decay;
    if (shift * m_LearningRate > maxStepMm * decay) m_LearningRate = maxStepMm * decay / shift;
    ModifyGradientByLearningRate();
    try {
      m_Metric->UpdateTransformParameters(m_Gradient);
    } catch (const itk::ExceptionObject&) {
      m_StopCondition = itk::StopConditionObjectToObjectOptimizerEnum::UPDATE_PARAMETERS_ERROR;
      m_StopConditionDescription << "UpdateTransformParameters error";
      StopOptimization();
      throw;
    }
    InvokeEvent(itk::IterationEvent());
  }

 private:
  double a_ = 1.0;
};

struct Failure {
  bool set = false;
  RegistrationError::Reason reason{};
  std::string message;
  int level = -1;
  double metric = kNaN;
};

// Stored values are used directly when the metric does not change under the volume's positive
// rescale (MI and correlation), or both volumes share it (mean squares compares values).
bool rawValuesAllowed(const Volume& v, const Volume& other, Metric metric) {
  if (!(v.rescaleSlope > 0.0)) return false;
  if (metric != Metric::MeanSquares) return true;
  return v.rescaleSlope == other.rescaleSlope && v.rescaleIntercept == other.rescaleIntercept &&
         (v.type() == VoxelType::Float32) == (other.type() == VoxelType::Float32);
}

// One pyramid level as ITK sees it: views on the fixed and moving level volumes (the originals
// when nothing needs averaging or converting), with their masks.
struct LevelData {
  // On the heap, so that `fixed` and `moving` stay valid when a LevelData is moved (returned from
  // prepareLevel, emplaced in an optional).
  std::unique_ptr<Volume> fixedOwned, movingOwned;
  const Volume* fixed = nullptr;
  const Volume* moving = nullptr;
  Img<float>::Pointer fixedImage, movingImage;
  std::unique_ptr<Mask> fixedMask, movingMask;
  double voxelMm = 0.0;  // the fixed level voxel's largest edge: the optimiser's first step
};

struct Context {
  const Volume& fixed;
  const Volume& moving;
  const RegistrationParams& p;
  double fixedThreshold, movingThreshold;
  double fixedLowest, movingLowest;  // smallest finite values: what non-finite voxels become
  // Mattes MI with histogramClamp > 0: values outside these ranges are clamped, so that the
  // histogram bins fall where most voxels are instead of being spread up to a single hot voxel.
  std::pair<double, double> fixedRange, movingRange;
  bool clamp() const { return p.metric == Metric::MattesMI && p.histogramClamp > 0.0; }
};

// Per-axis factors bringing voxels of `v` towards `targetMm` (never finer than they are, at least
// 4 voxels left per axis); `round` for the fixed grid, floor for the moving one, which is only
// averaged where it is finer than the level.
glm::ivec3 shrinkFactors(const Volume& v, double targetMm, bool round) {
  const dvec3 sp = v.spacing();
  glm::ivec3 f;
  for (int d = 0; d < 3; ++d) {
    const double r = targetMm / sp[d];
    f[d] = std::clamp(int(round ? std::lround(r) : std::floor(r + 1e-6)), 1, std::max(1, v.dims()[d] / 4));
  }
  return f;
}

LevelData prepareLevel(const Context& c, double targetMm) {
  LevelData L;
  const auto side = [&](const Volume& v, const Volume& other, bool round, double lowest, std::unique_ptr<Volume>& owned,
                        const Volume*& used, Img<float>::Pointer& image) {
    const glm::ivec3 f = shrinkFactors(v, targetMm, round);
    // Clamping (below) changes a copy, never our voxels.
    if (f == glm::ivec3(1) && v.type() == VoxelType::Float32 && rawValuesAllowed(v, other, c.p.metric) && allFinite(v) &&
        !c.clamp()) {
      used = &v;  // viewed in place: no copy
    } else {
      owned = std::make_unique<Volume>(blockAverage(v, f, lowest));
      used = owned.get();
    }
    image = imageView<float>(*used, used->voxels<float>().data());
  };
  side(c.fixed, c.moving, true, c.fixedLowest, L.fixedOwned, L.fixed, L.fixedImage);
  side(c.moving, c.fixed, false, c.movingLowest, L.movingOwned, L.moving, L.movingImage);
  if (c.clamp())
    for (auto [vol, range] : {std::pair{&L.fixedOwned, c.fixedRange}, std::pair{&L.movingOwned, c.movingRange}}) {
      const auto x = (*vol)->voxels<float>();
      const float lo = float(range.first), hi = float(range.second);
      parallelFor(0, std::int64_t(x.size()), [&](std::int64_t i) { x[std::size_t(i)] = std::clamp(x[std::size_t(i)], lo, hi); });
    }
  if (c.p.fixedMask.enabled) L.fixedMask = makeMask(*L.fixed, c.fixedThreshold);
  if (c.p.movingMask.enabled) L.movingMask = makeMask(*L.moving, c.movingThreshold);
  const dvec3 sp = L.fixed->spacing();
  L.voxelMm = std::max({sp.x, sp.y, sp.z});
  return L;
}

class Runner {
 public:
  using FixedImage = Img<float>;
  using MovingImage = Img<float>;
  // The virtual domain (the fixed level grid) holds no pixels but must be floating point.
  using VirtualImage = Img<float>;
  using MetricBase = itk::ImageToImageMetricv4<FixedImage, MovingImage, VirtualImage>;
  using Method = itk::ImageRegistrationMethodv4<FixedImage, MovingImage, itk::Transform<double, kDim, kDim>, VirtualImage>;
  using Optimizer = itk::GradientDescentOptimizerv4Template<double>;
  using Scales = itk::RegistrationParameterScalesFromPhysicalShift<MetricBase>;

  explicit Runner(const Context& c) : c_(c) {}

  typename MetricBase::Pointer makeMetric(const LevelData& L) const {
    typename MetricBase::Pointer metric;
    switch (c_.p.metric) {
      case Metric::MattesMI: {
        auto mi = itk::MattesMutualInformationImageToImageMetricv4<FixedImage, MovingImage, VirtualImage>::New();
        mi->SetNumberOfHistogramBins(itk::SizeValueType(c_.p.histogramBins));
        metric = mi;
        break;
      }
      case Metric::MeanSquares: metric = itk::MeanSquaresImageToImageMetricv4<FixedImage, MovingImage, VirtualImage>::New(); break;
      case Metric::Correlation: metric = itk::CorrelationImageToImageMetricv4<FixedImage, MovingImage, VirtualImage>::New(); break;
    }
    // The moving image's gradient by central differences at the samples: a precomputed gradient
    // image (24 bytes a voxel, smoothed by a voxel) measured no faster on the ACRIN PET and less
    // accurate. The fixed gradient is not used by these metrics.
    metric->SetUseMovingImageGradientFilter(false);
    metric->SetUseFixedImageGradientFilter(false);
    // No fixed mask in the metric: the samples are drawn inside it (a mask lookup per sample and
    // iteration saved).
    if (L.movingMask) metric->SetMovingImageMask(L.movingMask->object);
    metric->SetMaximumNumberOfWorkUnits(itk::ThreadIdType(c_.p.threads));
    return metric;
  }

  // The metric at fixed `points` on one level's unsmoothed images: the same yardstick for any transform.
  class Yardstick {
   public:
    Yardstick(const Runner& r, const LevelData& L, const std::vector<dvec3>& points) : metric_(r.makeMetric(L)) {
      metric_->SetFixedImage(L.fixedImage);
      metric_->SetMovingImage(L.movingImage);
      metric_->SetMovingTransform(transform_);
      metric_->SetVirtualDomain(L.fixedImage->GetSpacing(), L.fixedImage->GetOrigin(), L.fixedImage->GetDirection(),
                                L.fixedImage->GetLargestPossibleRegion());
      metric_->SetVirtualSampledPointSet(toPointSet<typename MetricBase::VirtualPointSetType>(points));
      metric_->UseSampledPointSetOn();
      metric_->UseVirtualSampledPointSetOn();
      metric_->Initialize();
    }
    double operator()(const dmat4& movingFromFixed) {
      itk::Matrix<double, 3, 3> a;
      itk::Vector<double, 3> o;
      for (unsigned r = 0; r < 3; ++r) {
        for (unsigned c = 0; c < 3; ++c) a(r, c) = movingFromFixed[int(c)][int(r)];
        o[r] = movingFromFixed[3][int(r)];
      }
      transform_->SetMatrix(a);
      transform_->SetOffset(o);
      return metric_->GetValue();
    }

   private:
    typename MetricBase::Pointer metric_;
    AffineTransform::Pointer transform_ = AffineTransform::New();
  };

  RegistrationResult run(RegistrationResult result) {
    const RegistrationParams& p = c_.p;
    const int levels = int(p.levels.size());
    const dmat4 movingFromFixed0 = glm::inverse(result.init.fixedFromMoving);
    const double finest = [&] {
      const dvec3 sp = c_.fixed.spacing();
      return std::min({sp.x, sp.y, sp.z});
    }();

    // The finest level first: its points check the overlap now and judge the result at the end.
    LevelData last = prepareLevel(c_, p.levels.back().shrink * finest);
    const std::vector<dvec3> points =
        samplePoints(*last.fixed, last.fixedMask.get(), std::min(p.samples, 20000), Sampling::Random, p.seed ^ 0x9e3779b9u);
    if (int(points.size()) < kMinSamples)
      throw RegistrationError(RegistrationError::Reason::TooFewSamples,
                              "only " + std::to_string(points.size()) + " sample points found in the fixed mask", -1,
                              kNaN, {c_.fixed.metadata.sourcePath});
    std::size_t overlapping = 0;
    for (const dvec3& q : points) overlapping += insideGrid(c_.moving, transformPoint(movingFromFixed0, q));
    if (overlapping < std::max<std::size_t>(kMinSamples / 4, points.size() / 50))
      throw RegistrationError(RegistrationError::Reason::NoOverlap,
                              "after the " + std::string(toString(result.init.method)) + " initialisation only " +
                                  std::to_string(overlapping) + " of " + std::to_string(points.size()) +
                                  " fixed sample points fall inside the moving volume");
    // Rotations turn about the fixed body's centre: small, well-scaled parameters.
    dvec3 center(0.0);
    for (const dvec3& q : points) center += q;
    center /= double(points.size());
    MatrixTransform::Pointer transform = makeTransform(p.mode, movingFromFixed0, center);

    result.levels.resize(std::size_t(levels));
    Failure failure;
    double lastMetric = kNaN;
    for (int level = 0; level < levels; ++level) {
      const Level& lv = p.levels[std::size_t(level)];
      std::optional<LevelData> coarse;
      if (level + 1 < levels) coarse.emplace(prepareLevel(c_, lv.shrink * finest));
      LevelData& L = coarse ? *coarse : last;
      LevelReport& rep = result.levels[std::size_t(level)];
      rep.level = lv;
      const double maskFraction = L.fixedMask ? double(L.fixedMask->count) / double(L.fixed->voxelCount()) : 1.0;
      const double candidates = double(L.fixed->voxelCount()) * maskFraction;
      if (candidates < kMinSamples)
        throw RegistrationError(RegistrationError::Reason::TooFewSamples,
                                "the fixed mask leaves " + std::to_string(std::int64_t(candidates)) +
                                    " voxels at this level, fewer than " + std::to_string(kMinSamples),
                                level, lastMetric, {c_.fixed.metadata.sourcePath});
      rep.samples = int(std::min(double(p.samples), candidates));
      // The finest level runs `finestRounds` times, each from the last result with fresh samples,
      // and the parameters are averaged: the optimum of one random sample set scatters by about a
      // millimetre on a PET, the mean of several scatters less.
      const int rounds = level + 1 == levels ? p.finestRounds : 1;
      std::vector<double> mean(transform->GetNumberOfParameters(), 0.0);
      for (int round = 0; round < rounds; ++round) {
        runLevel(L, level, levels, round, transform, rep, failure, lastMetric);
        if (failure.set) throw RegistrationError(failure.reason, failure.message, failure.level, failure.metric);
        const auto& q = transform->GetParameters();
        for (std::size_t i = 0; i < mean.size(); ++i) mean[i] += q[unsigned(i)] / rounds;
      }
      if (rounds > 1) {
        typename MatrixTransform::ParametersType q(unsigned(mean.size()));
        for (std::size_t i = 0; i < mean.size(); ++i) q[unsigned(i)] = mean[i];
        transform->SetParameters(q);  // versor components near each other: their mean is a versor
      }
    }

    const dmat4 movingFromFixed = toGlm(*transform);
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r)
        if (!std::isfinite(movingFromFixed[c][r]))
          throw RegistrationError(RegistrationError::Reason::Diverged, "the transform is not finite", levels - 1,
                                  lastMetric);
    if (std::abs(glm::determinant(glm::dmat3(movingFromFixed))) < 1e-6)
      throw RegistrationError(RegistrationError::Reason::Diverged, "the transform collapsed (singular matrix)",
                              levels - 1, lastMetric);
    result.fixedFromMoving = glm::inverse(movingFromFixed);

    // Never return a transform the metric finds worse than the start. "Worse" is measured against
    // what a shift of one voxel (of the coarser image) from the start costs: an already aligned
    // pair may end a fraction of a voxel away, a bad run ends much further.
    Yardstick metricAt(*this, last, points);
    const double before = metricAt(movingFromFixed0);
    const double after = metricAt(movingFromFixed);
    const auto voxelEdge = [](const Volume& v) {
      const dvec3 sp = v.spacing();
      return std::cbrt(sp.x * sp.y * sp.z);
    };
    const double h = std::max(voxelEdge(*last.fixed), voxelEdge(*last.moving));
    double oneVoxel = 0.0;
    for (int axis = 0; axis < 3; ++axis)
      for (double sign : {-1.0, 1.0}) {
        dvec3 d(0.0);
        d[axis] = sign * h;
        oneVoxel += std::abs(metricAt(movingFromFixed0 * translation(d)) - before) / 6.0;
      }
    result.finalMetric = after;
    if (!std::isfinite(after) || after > before + 0.25 * oneVoxel + 1e-12 * std::abs(before)) {
      char buf[220];
      std::snprintf(buf, sizeof buf,
                    "the metric got worse than at the initialisation (%.6g before, %.6g after; a one-voxel shift "
                    "changes it by %.3g)",
                    before, after, oneVoxel);
      throw RegistrationError(RegistrationError::Reason::NotImproved, buf, levels - 1, after);
    }

    result.optimised = true;
    result.itkTransformType =
        p.mode == Mode::Rigid ? "VersorRigid3DTransform_double_3_3" : "AffineTransform_double_3_3";
    const auto& params = transform->GetParameters();
    result.itkParameters.assign(params.begin(), params.end());
    const auto ctr = transform->GetCenter();
    result.itkCenter = {ctr[0], ctr[1], ctr[2]};
    return result;
  }

 private:
  // One level: ITK's v4 method on this level's images (one ITK level, its smoothing sigma), the
  // transform optimised in place.
  void runLevel(const LevelData& L, int level, int levels, int round, MatrixTransform* transform, LevelReport& rep,
                Failure& failure, double& lastMetric) const {
    const RegistrationParams& p = c_.p;
    auto metric = makeMetric(L);
    auto scales = Scales::New();
    scales->SetMetric(metric);
    const bool stochastic = p.optimiser == Optimiser::Stochastic;
    const double firstStep = p.maxStepMm > 0.0 ? p.maxStepMm : L.voxelMm;
    typename Optimizer::Pointer optimizer;
    if (stochastic) {
      auto sgd = StochasticDescent::New();
      // Finer levels (and later rounds) start within about a voxel of their optimum: a step of a
      // voxel would first throw them away from it (measured: docs/registration.md, "Accuracy and speed").
      sgd->maxStepMm = firstStep * (level > 0 || round > 0 ? 0.3 : 1.0);
      sgd->A = p.gainA;
      sgd->alpha = p.gainAlpha;
      optimizer = sgd.GetPointer();
    } else {
      auto rsgd = itk::RegularStepGradientDescentOptimizerv4<double>::New();
      // Later rounds start next to the optimum: a quarter of the first step.
      const double step = firstStep * (round > 0 ? 0.25 : 1.0);
      rsgd->SetLearningRate(step);
      rsgd->SetMinimumStepLength(std::min(p.minStepMm, 0.5 * step));
      rsgd->SetRelaxationFactor(0.7);
      rsgd->SetGradientMagnitudeTolerance(1e-12);
      optimizer = rsgd.GetPointer();
    }
    optimizer->SetScalesEstimator(scales);
    optimizer->SetDoEstimateLearningRateOnce(false);
    optimizer->SetDoEstimateLearningRateAtEachIteration(false);
    optimizer->SetNumberOfIterations(itk::SizeValueType(p.maxIterations));
    optimizer->SetReturnBestParametersAndValue(false);
    optimizer->SetNumberOfWorkUnits(itk::ThreadIdType(p.threads));

    auto method = Method::New();
    method->SetFixedImage(L.fixedImage);
    method->SetMovingImage(L.movingImage);
    method->SetMetric(metric);
    method->SetOptimizer(optimizer);
    method->SetInitialTransform(transform);
    method->InPlaceOn();
    method->SetNumberOfWorkUnits(itk::ThreadIdType(p.threads));
    method->SetNumberOfLevels(1);
    typename Method::ShrinkFactorsPerDimensionContainerType one;
    one.Fill(1);
    method->SetShrinkFactorsPerDimension(0, one);
    typename Method::SmoothingSigmasArrayType sigma;
    sigma.SetSize(1);
    sigma[0] = rep.level.sigmaMm;
    method->SetSmoothingSigmasPerLevel(sigma);
    method->SetSmoothingSigmasAreSpecifiedInPhysicalUnits(true);
    // Samples drawn here (inside the fixed mask), so ITK's own sampling is off.
    method->SetMetricSamplingStrategy(Method::MetricSamplingStrategyEnum::NONE);
    // Each level (and round) draws from its own seed; the stochastic optimiser draws a new set
    // after every iteration from the same sequence, so a run is repeatable.
    std::mt19937 seeds(p.seed + 7919u * unsigned(level + 1) + 104729u * unsigned(round));
    const int wanted = rep.samples;
    const auto draw = [&] {
      auto set = toPointSet<typename MetricBase::VirtualPointSetType>(
          samplePoints(*L.fixed, L.fixedMask.get(), wanted, p.sampling, unsigned(seeds())));
      // The metric reads the set it was given at its next evaluation; the bin ranges it set up
      // from the first set stay (values outside fall in the end bins).
      metric->SetVirtualSampledPointSet(set);
      return set->GetNumberOfPoints();
    };
    const auto drawn = draw();
    if (round == 0) rep.samples = int(drawn);
    metric->UseSampledPointSetOn();
    metric->UseVirtualSampledPointSetOn();
    // Polyak-Ruppert averaging: the mean of the last iterates is nearer the optimum than any one
    // of them, each of which carries the noise of its sample set.
    const int averageFrom =
        stochastic ? p.maxIterations - std::max(1, int(std::lround(p.averagedFraction * p.maxIterations))) : p.maxIterations;
    std::vector<double> sum(transform->GetNumberOfParameters(), 0.0);
    int summed = 0;

    const auto fail = [&](RegistrationError::Reason r, std::string msg) {
      if (failure.set) return;
      failure = {true, r, std::move(msg), level, lastMetric};
      optimizer->StopOptimization();
    };
    // The moving volume must keep overlapping the samples: checked after every iteration and at
    // the end, since the optimiser stops without an iteration event when its last step left every
    // sample outside (the metric then has no gradient).
    const auto checkOverlap = [&] {
      const auto valid = std::int64_t(metric->GetNumberOfValidPoints());
      if (valid < std::max<std::int64_t>(kMinSamples / 4, rep.samples / 20))
        fail(RegistrationError::Reason::Diverged, "the moving volume left the fixed one: " + std::to_string(valid) +
                                                      " of " + std::to_string(rep.samples) + " samples overlap");
    };
    auto onIteration = LambdaCommand::New();
    onIteration->fn = [&](const itk::EventObject& e) {
      if (!itk::IterationEvent().CheckEvent(&e) || failure.set) return;
      const double value = optimizer->GetValue();
      const int it = int(optimizer->GetCurrentIteration());
      if (rep.iterations == 0) rep.firstMetric = value;
      ++rep.iterations;
      rep.finalMetric = value;
      if (!std::isfinite(value)) {
        fail(RegistrationError::Reason::Diverged, "the metric is not finite");
        return;
      }
      checkOverlap();
      if (failure.set) return;
      lastMetric = value;
      if (it >= averageFrom) {
        const auto& q = transform->GetParameters();
        for (std::size_t i = 0; i < sum.size(); ++i) sum[i] += q[unsigned(i)];
        ++summed;
      }
      if (stochastic) draw();
      if (p.cancel && p.cancel->load()) {
        fail(RegistrationError::Reason::Cancelled, "cancelled");
        return;
      }
      if (p.progress && !p.progress(Progress{level, levels, it, p.maxIterations, value}))
        fail(RegistrationError::Reason::Cancelled, "cancelled by the progress callback");
    };
    optimizer->AddObserver(itk::IterationEvent(), onIteration);
    if (p.cancel && p.cancel->load()) {
      failure = {true, RegistrationError::Reason::Cancelled, "cancelled", level, lastMetric};
      return;
    }
    try {
      method->Update();
    } catch (const itk::ExceptionObject& e) {
      if (!failure.set) {
        const std::string what = e.GetDescription();
        const bool outside = what.find("outside") != std::string::npos || what.find("summed to zero") != std::string::npos;
        failure = {true, RegistrationError::Reason::Diverged,
                   outside ? "the moving volume left the fixed one (ITK: " + what + ")" : "ITK: " + what, level,
                   lastMetric};
      }
      return;
    }
    if (!failure.set) checkOverlap();
    rep.stopReason = optimizer->GetStopConditionDescription();
    if (!failure.set && summed > 1) {
      typename MatrixTransform::ParametersType q(unsigned(sum.size()));
      for (std::size_t i = 0; i < sum.size(); ++i) q[unsigned(i)] = sum[i] / summed;
      transform->SetParameters(q);  // versors near each other: their mean is near a versor (normalised by ITK)
    }
  }

  const Context& c_;
};

void checkParams(const RegistrationParams& p) {
  if (p.levels.empty() || p.levels.size() > 8) throw ArgumentError("levels: 1 to 8 pyramid levels");
  for (const Level& l : p.levels) {
    if (l.shrink < 1 || l.shrink > 64) throw ArgumentError("levels: shrink factors from 1 to 64");
    if (!(l.sigmaMm >= 0.0 && l.sigmaMm <= 100.0)) throw ArgumentError("levels: smoothing sigma from 0 to 100 mm");
  }
  if (p.samples < kMinSamples || p.samples > 100000000)
    throw ArgumentError("samples: " + std::to_string(kMinSamples) + " to 100000000 metric samples, not " +
                        std::to_string(p.samples));
  if (p.histogramBins < 8 || p.histogramBins > 1024) throw ArgumentError("histogram bins: 8 to 1024");
  if (!(p.histogramClamp >= 0.0 && p.histogramClamp < 0.25)) throw ArgumentError("histogram clamp: 0 to 0.25");
  if (!(p.gainA >= 0.0 && p.gainA <= 1e6)) throw ArgumentError("gain stability constant A: 0 to 1000000");
  if (!(p.gainAlpha > 0.0 && p.gainAlpha <= 2.0)) throw ArgumentError("gain decay exponent alpha: above 0, at most 2");
  if (!(p.averagedFraction > 0.0 && p.averagedFraction <= 1.0))
    throw ArgumentError("averaged fraction of the iterations: above 0, at most 1");
  if (p.maxIterations < 1 || p.maxIterations > 100000) throw ArgumentError("iterations: 1 to 100000 per level");
  if (!(p.maxStepMm >= 0.0 && p.maxStepMm < 1e4)) throw ArgumentError("maximum step: 0 to 10000 mm");
  if (!(p.minStepMm > 0.0 && p.minStepMm < 1e3)) throw ArgumentError("minimum step: above 0 and below 1000 mm");
  if (p.threads < 0) throw ArgumentError("threads: 0 or more");
  if (p.finestRounds < 1 || p.finestRounds > 100) throw ArgumentError("finest rounds: 1 to 100");
}

// The values between the `tail` and 1 - `tail` quantiles.
std::pair<double, double> percentileRange(const Volume& v, double tail) {
  const std::int64_t n = v.voxelCount();
  const std::int64_t stride = std::max<std::int64_t>(1, n / 1000000);
  std::vector<double> values;
  for (std::int64_t i = 0; i < n; i += stride) {
    const double x = v.storedValue(std::size_t(i)) * v.rescaleSlope + v.rescaleIntercept;
    if (std::isfinite(x)) values.push_back(x);
  }
  auto at = [&](double q) {
    auto it = values.begin() + std::ptrdiff_t(q * double(values.size() - 1));
    std::nth_element(values.begin(), it, values.end());
    return *it;
  };
  const double lo = at(tail), hi = at(1.0 - tail);
  return {lo, hi > lo ? hi : lo + 1.0};
}

// Returns the smallest finite value.
double checkNotConstant(const Volume& v, const char* which) {
  const auto [lo, hi] = v.valueRange();
  if (!(hi > lo))
    throw RegistrationError(RegistrationError::Reason::ConstantImage,
                            std::string("the ") + which + " volume is constant (every voxel " + std::to_string(lo) +
                                "): no image to align",
                            -1, kNaN, {v.metadata.sourcePath});
  return lo;
}

// A mask needs enough voxels at full resolution (each level checks its own count again).
void checkMask(const Volume& v, double threshold, const char* which) {
  const glm::ivec3 n = v.dims();
  std::vector<std::int64_t> perSlice(std::size_t(n.z), 0);
  parallelFor(0, n.z, [&](std::int64_t k) {
    std::int64_t c = 0;
    for (int j = 0; j < n.y; ++j)
      for (int i = 0; i < n.x; ++i) c += v.value(i, j, int(k)) > threshold;
    perSlice[std::size_t(k)] = c;
  });
  std::int64_t count = 0;
  for (auto c : perSlice) count += c;
  if (count < kMinSamples)
    throw RegistrationError(RegistrationError::Reason::TooFewSamples,
                            std::string("the ") + which + " mask (values above " + std::to_string(threshold) +
                                ") holds " + std::to_string(count) + " voxels, fewer than the " +
                                std::to_string(kMinSamples) + " a metric needs",
                            -1, kNaN, {v.metadata.sourcePath});
}

}  // namespace

RegistrationResult registerVolumes(const Volume& fixed, const Volume& moving, const RegistrationParams& params) {
  const auto t0 = std::chrono::steady_clock::now();
  checkParams(params);
  itk::Object::SetGlobalWarningDisplay(false);  // problems reach the caller as typed errors
  RegistrationParams p = params;
  if (p.threads == 0) p.threads = defaultThreadCount();

  RegistrationResult result;
  result.init = chooseInitialisation(fixed, moving, p);
  const auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  if (p.init == Init::Auto && result.init.method == Init::Frame && !p.refineSameFrame) {
    result.seconds = elapsed();
    return result;  // one Frame of Reference: the identity, as the scanner measured it
  }

  const double fixedLowest = checkNotConstant(fixed, "fixed");
  const double movingLowest = checkNotConstant(moving, "moving");
  const Context ctx{fixed,
                    moving,
                    p,
                    p.fixedMask.threshold.value_or(bodyThreshold(fixed)),
                    p.movingMask.threshold.value_or(bodyThreshold(moving)),
                    fixedLowest,
                    movingLowest,
                    p.histogramClamp > 0.0 ? percentileRange(fixed, p.histogramClamp) : std::pair{0.0, 0.0},
                    p.histogramClamp > 0.0 ? percentileRange(moving, p.histogramClamp) : std::pair{0.0, 0.0}};
  if (p.fixedMask.enabled) checkMask(fixed, ctx.fixedThreshold, "fixed");
  if (p.movingMask.enabled) checkMask(moving, ctx.movingThreshold, "moving");
  result = Runner(ctx).run(result);
  flagSuspect(moving, result);
  result.seconds = elapsed();
  return result;
}

void writeItkTransform(const RegistrationResult& r, const std::string& path) {
  MatrixTransform::Pointer t;
  if (r.itkTransformType.rfind("VersorRigid3DTransform", 0) == 0)
    t = RigidTransform::New().GetPointer();
  else
    t = AffineTransform::New().GetPointer();
  if (r.optimised) {
    itk::Point<double, 3> c;
    for (unsigned d = 0; d < 3; ++d) c[d] = r.itkCenter[int(d)];
    t->SetCenter(c);
    typename MatrixTransform::ParametersType params(unsigned(r.itkParameters.size()));
    for (unsigned i = 0; i < params.size(); ++i) params[i] = r.itkParameters[i];
    t->SetParameters(params);
  } else {
    t = makeTransform(Mode::Affine, glm::inverse(r.fixedFromMoving), dvec3(0.0));
  }
  // Through writeFileAtomically, so that a failed write keeps the previous file. ITK chooses the
  // format by the file's extension, so it writes a temporary name that ends like the target's,
  // renamed to the temporary file writeFileAtomically then renames over the target. ITK's text
  // writer does not report a short write (a full disk): the file is read back before it counts.
  writeFileAtomically(path, [&](const std::filesystem::path& tmp) {
    const bool direct = tmp == std::filesystem::path(path);  // a device or a pipe
    const std::filesystem::path named =
        direct ? tmp : std::filesystem::path(tmp.string() + std::filesystem::path(path).extension().string());
    std::error_code ec;
    const auto fail = [&](const std::string& why) {
      if (!direct) std::filesystem::remove(named, ec);
      return IoError("cannot write the ITK transform: " + why, {path});
    };
    try {
      auto writer = itk::TransformFileWriterTemplate<double>::New();
      writer->SetInput(t);
      writer->SetFileName(named.string());
      writer->Update();
      if (direct) return;
      auto reader = itk::TransformFileReaderTemplate<double>::New();
      reader->SetFileName(named.string());
      reader->Update();
      const auto* list = reader->GetTransformList();
      const auto equal = [](const auto& a, const auto& b) {
        bool same = a.size() == b.size();
        for (unsigned i = 0; same && i < a.size(); ++i) same = std::abs(a[i] - b[i]) <= 1e-9 * (1.0 + std::abs(b[i]));
        return same;
      };
      const bool same = list && list->size() == 1 && equal(list->front()->GetParameters(), t->GetParameters()) &&
                        equal(list->front()->GetFixedParameters(), t->GetFixedParameters());
      if (!same) throw fail("the file written does not read back as the transform (disk full?)");
    } catch (const itk::ExceptionObject& e) {
      throw fail(e.GetDescription());
    } catch (const IoError&) {
      throw;
    } catch (const std::exception& e) {  // ITK's text reader parses numbers with the standard library
      throw fail(e.what());
    }
    std::filesystem::rename(named, tmp, ec);
    if (ec) throw fail(ec.message());
  });
}

}  // namespace vobj::registration
