// `vobj about`: build configuration, so bug reports say what was running.
#include <omp.h>

#include <cstdio>
#include <string>
#include <glm/glm.hpp>

#include "command.h"
#include "frame_share.h"
#include "vobj/core/parallel.h"
#ifdef VOBJ_HAVE_RENDER
#include "vobj/render/renderers/segmented_renderer.h"
#endif

namespace {
vobj::cli::Registrar reg{"about", "Print version, build options and thread count", [](CLI::App&) {
                           return [] {
                             std::printf("vobj %s\n", VOBJ_VERSION);
                             std::printf("threads: %d (of %d processors)\n", vobj::defaultThreadCount(),
                                         omp_get_num_procs());
                             std::printf("GLM %d, OpenMP %d\n", GLM_VERSION, _OPENMP);
#ifdef VOBJ_HAVE_IO
                             std::printf("io: yes\n");
#endif
#ifdef VOBJ_HAVE_RENDER
                             {
                               using vobj::render::SegmentedRenderer;
                               const int lanes = SegmentedRenderer::packetLanesAvailable();
                               if (lanes > 0)
                                 std::printf("render: yes; segmented renderer kernels: %s, %d lanes as two vectors of %d\n",
                                             SegmentedRenderer::packetKernelName().c_str(), lanes, lanes / 2);
                               else
                                 std::printf("render: yes; segmented renderer kernels: scalar\n");
                               std::printf("SIMD targets: %s; VOBJ_SIMD=avx2 (or another of them) limits the target, "
                                           "0 runs the scalar kernel\n",
                                           SegmentedRenderer::packetTargets().c_str());
                             }
#endif
                             const std::string mpi = vobj::cli::FrameShare::library();
                             std::printf("MPI: %s\n", mpi.empty() ? "no (mpirun -np N vobj animate needs libopenmpi-dev)"
                                                                  : (mpi + "; mpirun -np N vobj animate shares the frames").c_str());
                             return 0;
                           };
                         }};
}  // namespace
