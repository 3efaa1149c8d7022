#include "frame_share.h"

#include <cstdlib>
#include <vector>

#include "vobj/core/error.h"

#ifdef VOBJ_HAVE_MPI
// The C API only: Open MPI's and MPICH's mpi.h otherwise pull in their removed C++ bindings.
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace vobj::cli {

namespace {

// Open MPI's mpirun sets OMPI_COMM_WORLD_SIZE, PMIx-based launchers PMIX_RANK, MPICH's PMI_SIZE.
[[maybe_unused]] bool startedByMpirun() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE"})
    if (std::getenv(v)) return true;
  return false;
}

}  // namespace

#ifdef VOBJ_HAVE_MPI

FrameShare::FrameShare() {
  if (!startedByMpirun()) return;
  if (MPI_Init(nullptr, nullptr) != MPI_SUCCESS) throw vobj::Error("MPI_Init failed: cannot share the frames");
  initialised_ = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
  MPI_Comm local;
  MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &local);
  MPI_Comm_size(local, &localSize_);
  MPI_Comm_free(&local);
}

FrameShare::~FrameShare() {
  if (initialised_) MPI_Finalize();
}

bool FrameShare::allOk(bool ok) const {
  if (!initialised_) return ok;
  int mine = ok ? 1 : 0, all = 0;
  MPI_Allreduce(&mine, &all, 1, MPI_INT, MPI_LAND, MPI_COMM_WORLD);
  return all != 0;
}

std::string FrameShare::gather(const std::string& mine) const {
  if (!initialised_) return mine;
  const int n = int(mine.size());
  std::vector<int> counts(static_cast<std::size_t>(size_)), offsets(static_cast<std::size_t>(size_));
  MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  std::string all;
  if (leader()) {
    long long total = 0;
    for (int r = 0; r < size_; ++r) {
      offsets[std::size_t(r)] = int(total);
      total += counts[std::size_t(r)];
    }
    all.resize(std::size_t(total));
  }
  MPI_Gatherv(mine.data(), n, MPI_CHAR, all.data(), counts.data(), offsets.data(), MPI_CHAR, 0, MPI_COMM_WORLD);
  return all;
}

std::string FrameShare::library() {
  char v[MPI_MAX_LIBRARY_VERSION_STRING];
  int len = 0;
  MPI_Get_library_version(v, &len);
  std::string s(v, std::size_t(len));
  // "Open MPI v4.1.4, package: ..., ident: ..., repo rev: ..., date": the first field is enough.
  return s.substr(0, s.find(','));
}

#else

FrameShare::FrameShare() {
  if (startedByMpirun())
    throw vobj::ArgumentError("this vobj was built without MPI (libopenmpi-dev): run it without mpirun, or rebuild");
}
FrameShare::~FrameShare() = default;
bool FrameShare::allOk(bool ok) const { return ok; }
std::string FrameShare::gather(const std::string& mine) const { return mine; }
std::string FrameShare::library() { return ""; }

#endif

}  // namespace vobj::cli
