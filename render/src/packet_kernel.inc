// The packet kernels (mono_packet.h), written once over a SIMD backend and compiled once per
// instruction set: packet_avx2.cpp (8 lanes) and packet_avx512.cpp (16 lanes) each define, inside
// their own namespace and target pragma, the backend vocabulary used here and then include this
// file:
//   N (lanes), kAll (all lane bits), V / I / VM (float, int32 and lane-mask vectors),
//   add sub mul div sqrtV maxV set1 zeroV loadV storeV asFloat sampleT,
//   cmpgt cmplt cmpge cmpnlt sel zeroUnless zeroIf negIf mor mand mandnot bits fromBits,
//   set1i loadI storeI iadd isub imul imin imax iand sraV sllV srai<> slli<> srli<> icmpeq
//   icmpgt isel cvtt cvt,
//   gather32<Scale>(base, idx) (32-bit loads at base + Scale * idx), fromGroups() (a vector from
//   N / 8 ymm groups of 8 lanes), recordRow(), lo16 lo16u hi16.
// Every lane repeats the scalar kernel's float operations in the same order without FMA (the
// kernel files are compiled with -ffp-contract=off), so every backend gives the scalar bits.
// This file includes nothing: everything it uses is declared before its inclusion. It is included
// inside the backend's namespace (detail::avx2, avx2x2, avx512, avx512x2): the kernels go to an
// anonymous namespace, the entry points monoPacketBrick() and multiPacket() (mono_packet.h) follow.

namespace {

// prefetch(): how many steps ahead of a lane's sample its voxels are prefetched (6: the fastest
// of 1, 2, 3, 4, 6, 10 in `vobj bench layout`, docs/performance.md).
constexpr int kPrefetchSteps = 6;

// 8x8 transpose: afterwards r[c][l] is the former r[l][c].
[[gnu::always_inline]] inline void transpose8(__m256* r) {
  const __m256 t0 = _mm256_unpacklo_ps(r[0], r[1]), t1 = _mm256_unpackhi_ps(r[0], r[1]);
  const __m256 t2 = _mm256_unpacklo_ps(r[2], r[3]), t3 = _mm256_unpackhi_ps(r[2], r[3]);
  const __m256 t4 = _mm256_unpacklo_ps(r[4], r[5]), t5 = _mm256_unpackhi_ps(r[4], r[5]);
  const __m256 t6 = _mm256_unpacklo_ps(r[6], r[7]), t7 = _mm256_unpackhi_ps(r[6], r[7]);
  const __m256 u0 = _mm256_shuffle_ps(t0, t2, 0x44), u1 = _mm256_shuffle_ps(t0, t2, 0xEE);
  const __m256 u2 = _mm256_shuffle_ps(t1, t3, 0x44), u3 = _mm256_shuffle_ps(t1, t3, 0xEE);
  const __m256 u4 = _mm256_shuffle_ps(t4, t6, 0x44), u5 = _mm256_shuffle_ps(t4, t6, 0xEE);
  const __m256 u6 = _mm256_shuffle_ps(t5, t7, 0x44), u7 = _mm256_shuffle_ps(t5, t7, 0xEE);
  r[0] = _mm256_permute2f128_ps(u0, u4, 0x20);
  r[1] = _mm256_permute2f128_ps(u1, u5, 0x20);
  r[2] = _mm256_permute2f128_ps(u2, u6, 0x20);
  r[3] = _mm256_permute2f128_ps(u3, u7, 0x20);
  r[4] = _mm256_permute2f128_ps(u0, u4, 0x31);
  r[5] = _mm256_permute2f128_ps(u1, u5, 0x31);
  r[6] = _mm256_permute2f128_ps(u2, u6, 0x31);
  r[7] = _mm256_permute2f128_ps(u3, u7, 0x31);
}

// Transfer-table entries ti and ti + 1 of every lane: one 32-byte load per lane, an 8x8
// transpose per group of 8 lanes; e[c] is component c of entry ti (c < 4) and of ti + 1 (c >= 4).
[[gnu::always_inline]] inline void tableEntries(const float* const* tables, I ti, V* e) {
  alignas(64) std::int32_t tis[N];
  storeI(tis, ti);
  constexpr int G = N / 8;
  __m256 r[G][8];
  for (int g = 0; g < G; ++g) {
    for (int l = 0; l < 8; ++l) r[g][l] = _mm256_loadu_ps(tables[8 * g + l] + 4 * tis[8 * g + l]);
    transpose8(r[g]);
  }
  for (int c = 0; c < 8; ++c) {
    __m256 groups[G];
    for (int g = 0; g < G; ++g) groups[g] = r[g][c];
    e[c] = fromGroups(groups);
  }
}

[[gnu::always_inline]] inline I clampI(I v, I lo, I hi) { return imin(imax(v, lo), hi); }
// kernels.h's lerp(): a + (b - a) * f, no fused multiply-add.
[[gnu::always_inline]] inline V lerp(V a, V b, V f) { return add(a, mul(sub(b, a), f)); }
// (a.x*b.x + a.y*b.y) + a.z*b.z, glm::dot's order.
[[gnu::always_inline]] inline V dot3(V ax, V ay, V az, V bx, V by, V bz) {
  return add(add(mul(ax, bx), mul(ay, by)), mul(az, bz));
}
// detail::floorF(): float(int(x)), minus one where that exceeds x.
[[gnu::always_inline]] inline V floorV(V x) {
  const V t = cvt(cvtt(x));
  return sel(cmpgt(t, x), sub(t, set1(1.0f)), t);
}

// N loads of exactly one E each (sign- or zero-extended to 32 bits): for storage without
// padding (label volumes).
template <class E>
[[gnu::always_inline]] inline I gatherExact(const void* base, I idx) {
  const E* b = static_cast<const E*>(base);
  alignas(64) std::int32_t ii[N];
  storeI(ii, idx);
  alignas(64) std::int32_t v[N];
  for (int l = 0; l < N; ++l) {
    if constexpr (std::is_same_v<E, float>)
      v[l] = std::bit_cast<std::int32_t>(b[ii[l]]);
    else
      v[l] = std::int32_t(b[ii[l]]);
  }
  return loadI(v);
}

template <class T>
[[gnu::always_inline]] inline V gatherVoxel(const T* base, I addr) {
  const I raw = gather32<int(sizeof(T))>(base, addr);  // 4-byte loads (BrickedVolume::offX32() padding)
  if constexpr (std::is_same_v<T, float>) {
    return asFloat(raw);
  } else {
    I v;
    if constexpr (std::is_same_v<T, std::int16_t>)
      v = srai<16>(slli<16>(raw));
    else if constexpr (std::is_same_v<T, std::uint16_t>)
      v = iand(raw, set1i(0xFFFF));
    else
      v = iand(raw, set1i(0xFF));
    return cvt(v);
  }
}

// One axis of BrickedVolume::address(): (i >> s) * stride + ((i & (B - 1)) << local).
struct AxisOffset {
  __m128i s, local;
  I mask, stride;
  [[gnu::always_inline]] I operator()(I i) const { return iadd(imul(sraV(i, s), stride), sllV(iand(i, mask), local)); }
};

// Lane state, one segment per lane.
struct alignas(64) Lanes {
  float ox[N], oy[N], oz[N], dx[N], dy[N], dz[N];
  float ar[N], ag[N], ab[N], aa[N];
  float tx[N], ty[N], tz[N];
  std::int32_t k[N], kEnd[N];
  std::uint32_t seg[N], pixel[N];

  // Lane l takes the ray state of `pixel`: accumulated colour, direction to the viewer, samples.
  void start(int l, const PacketRays& rays, std::uint32_t px, std::int64_t k0, std::int64_t k1) {
    const glm::vec4& a = rays.acc[px];
    ar[l] = a.r;
    ag[l] = a.g;
    ab[l] = a.b;
    aa[l] = a.a;
    const glm::vec3& t = rays.toViewer[px];
    tx[l] = t.x;
    ty[l] = t.y;
    tz[l] = t.z;
    k[l] = std::int32_t(k0);
    kEnd[l] = std::int32_t(k1);
    pixel[l] = px;
  }
  // Eq. 1 for the lanes in `contrib`: acc += (1 - acc.a) * (rgb * alpha, alpha) (compositeOver()).
  [[gnu::always_inline]] void composite(int contrib, V r, V g, V b, V alpha) {
    const VM cm = fromBits(contrib);
    const V a0 = loadV(aa);
    const V w = sub(set1(1.0f), a0);
    storeV(ar, sel(cm, add(loadV(ar), mul(w, mul(r, alpha))), loadV(ar)));
    storeV(ag, sel(cm, add(loadV(ag), mul(w, mul(g, alpha))), loadV(ag)));
    storeV(ab, sel(cm, add(loadV(ab), mul(w, mul(b, alpha))), loadV(ab)));
    storeV(aa, sel(cm, add(a0, mul(w, alpha)), a0));
  }
};

// One object's constants and the evaluation of N lanes' samples of it: reconstruction,
// classification and shading, as sampleObject() / classifyShade() / shadeInline() do per sample.
template <class T>
struct ObjectKernel {
  const PacketObject& o;
  const T* base;
  I n1, nx, ny, nz, loX, hiX, hiY, hiZ, one, two, bmask, lnx, lny, lmx, lmy, lmz, lsy, lsz;
  __m128i bshift, lshift;
  AxisOffset offX, offY, offZ;
  V zero, onef, slope, icpt;
  std::ptrdiff_t rowOffset[12] = {};  // prefetch(): byte offsets of the rows from a cell's first voxel
  mutable std::uint64_t recordSamples = 0;  // samples shade() reconstructed from the records
  explicit ObjectKernel(const PacketObject& obj) : o(obj), base(static_cast<const T*>(obj.voxels)) {
    n1 = set1i(0);
    nx = set1i(o.dims.x - 1);
    ny = set1i(o.dims.y - 1);
    nz = set1i(o.dims.z - 1);
    loX = set1i(-2);
    hiX = set1i(o.dims.x + 1);
    hiY = set1i(o.dims.y + 1);
    hiZ = set1i(o.dims.z + 1);
    one = set1i(1);
    two = set1i(2);
    bshift = _mm_cvtsi32_si128(o.brickShift);
    lshift = _mm_cvtsi32_si128(o.leafShift);
    bmask = set1i((1 << o.brickShift) - 1);
    offX = {bshift, _mm_cvtsi32_si128(0), bmask, set1i(o.brickStride.x)};
    offY = {bshift, bshift, bmask, set1i(o.brickStride.y)};
    offZ = {bshift, _mm_cvtsi32_si128(2 * o.brickShift), bmask, set1i(o.brickStride.z)};
    lnx = set1i(o.leafNodes.x);
    lny = set1i(o.leafNodes.y);
    // Label volume: nearest voxel of p (LabelAccessor::at()).
    lmx = set1i(o.labels.dims.x - 1);
    lmy = set1i(o.labels.dims.y - 1);
    lmz = set1i(o.labels.dims.z - 1);
    lsy = set1i(int(o.labels.strideY));
    lsz = set1i(int(o.labels.strideZ));
    zero = zeroV();
    onef = set1(1.0f);
    slope = set1(o.slope);
    icpt = set1(o.icpt);
    const std::ptrdiff_t B = std::ptrdiff_t(1) << o.brickShift;
    const std::ptrdiff_t ry = (o.records ? 8 : std::ptrdiff_t(sizeof(T))) * B, rz = ry * B;
    if (o.records) {
      rowOffset[0] = 0;
      rowOffset[1] = ry;
      rowOffset[2] = rz;
      rowOffset[3] = ry + rz;
    } else {
      int n = 0;
      for (int z = 0; z < 2; ++z)
        for (int y = -1; y <= 2; ++y) rowOffset[n++] = y * ry + z * rz;
      rowOffset[n++] = -rz;
      rowOffset[n++] = ry - rz;
      rowOffset[n++] = 2 * rz;
      rowOffset[n++] = ry + 2 * rz;
    }
  }

  // Floors, limited and clamped indices of positions p (detail::axis(), cellOf()).
  struct Pos {
    V px, py, pz, flx, fly, flz;
    I ix, iy, iz, ax, ay, az;
  };
  [[gnu::always_inline]] Pos position(V px, V py, V pz) const {
    Pos q;
    q.px = px;
    q.py = py;
    q.pz = pz;
    q.flx = floorV(px);
    q.fly = floorV(py);
    q.flz = floorV(pz);
    q.ix = clampI(cvtt(q.flx), loX, hiX);
    q.iy = clampI(cvtt(q.fly), loX, hiY);
    q.iz = clampI(cvtt(q.flz), loX, hiZ);
    // Axis indices: m = cl(i - 1), a = cl(i) (the cell, cellOf()), b = cl(i + 1), c = cl(i + 2).
    q.ax = clampI(q.ix, n1, nx);
    q.ay = clampI(q.iy, n1, ny);
    q.az = clampI(q.iz, n1, nz);
    return q;
  }

  // Lanes of `mask` whose cell's octree leaf is visible (all of them without empty-space skipping).
  [[gnu::always_inline]] int leafVisible(const Pos& q, int mask) const {
    if (!o.skip) return mask;
    const I leaf = iadd(sraV(q.ax, lshift), imul(lnx, iadd(sraV(q.ay, lshift), imul(lny, sraV(q.az, lshift)))));
    const I lb = iand(gather32<1>(o.leafBits, leaf), set1i(0xFF));
    return mask & ~bits(icmpeq(lb, set1i(0)));
  }

  // Prefetches what shade() will read for positions p: the four corner-record rows of the cell
  // (records), else the twelve voxel rows of the value and the gradient (rows y - 1 .. y + 2 at
  // z and z + 1, rows y and y + 1 at z - 1 and z + 2). Rows across a brick border are missed
  // (a prefetch of a wrong line is harmless); positions outside the grid are clamped.
  [[gnu::always_inline]] void prefetch(V px, V py, V pz) const {
    const I a = iadd(offX(clampI(cvtt(px), n1, nx)), iadd(offY(clampI(cvtt(py), n1, ny)), offZ(clampI(cvtt(pz), n1, nz))));
    alignas(64) std::int32_t ai[N];
    storeI(ai, a);
    // Integer address arithmetic: a row offset may point outside the allocation.
    if (o.records) {
      const std::uintptr_t rb = reinterpret_cast<std::uintptr_t>(o.records);
      for (int l = 0; l < N; ++l) {
        const std::uintptr_t p = rb + 8 * std::uintptr_t(std::uint32_t(ai[l]));
        for (int r = 0; r < 4; ++r) _mm_prefetch(reinterpret_cast<const char*>(p + std::uintptr_t(rowOffset[r])), _MM_HINT_T0);
      }
    } else {
      const std::uintptr_t vb = reinterpret_cast<std::uintptr_t>(o.voxels);
      for (int l = 0; l < N; ++l) {
        const std::uintptr_t p = vb + sizeof(T) * std::uintptr_t(std::uint32_t(ai[l]));
        for (int r = 0; r < 12; ++r) _mm_prefetch(reinterpret_cast<const char*>(p + std::uintptr_t(rowOffset[r])), _MM_HINT_T0);
      }
    }
  }

  // Lanes of `work` with non-zero alpha; for them r, g, b (shaded) and alphaOut (opacity).
  [[gnu::always_inline]] int shade(const Pos& q, int work, V tvx, V tvy, V tvz, V& r, V& g, V& b,
                                   V& alphaOut) const {
    const V px = q.px, py = q.py, pz = q.pz, flx = q.flx, fly = q.fly, flz = q.flz;
    const I ix = q.ix, iy = q.iy, iz = q.iz, ax = q.ax, ay = q.ay, az = q.az;
    const LabelAccessor& la = o.labels;
    const glm::mat3& M = o.gradientToWorld;
    const std::vector<FrameLights::L>& lights = o.lights->lights;

    const V fx = sub(px, flx), fy = sub(py, fly), fz = sub(pz, flz);
    // Region of every lane (PreparedObject::regionAt(labelAccess.at(p))), and its table and
    // material as lane vectors; one broadcast when all working lanes share a region.
    alignas(64) std::int32_t reg[N] = {};
    bool uniform = true;
    if (o.labelled) {
      const V h = set1(0.5f);
      const I qx = clampI(cvtt(floorV(add(px, h))), n1, lmx);
      const I qy = clampI(cvtt(floorV(add(py, h))), n1, lmy);
      const I qz = clampI(cvtt(floorV(add(pz, h))), n1, lmz);
      const I li = iadd(qx, iadd(imul(qy, lsy), imul(qz, lsz)));
      I lab;
      switch (la.type) {
        case VoxelType::UInt8:
          lab = gatherExact<std::uint8_t>(la.data, li);
          break;
        case VoxelType::Int16:
          lab = gatherExact<std::int16_t>(la.data, li);
          break;
        case VoxelType::UInt16:
          lab = gatherExact<std::uint16_t>(la.data, li);
          break;
        default:
          lab = cvtt(asFloat(gatherExact<float>(la.data, li)));
          break;
      }
      alignas(64) std::int32_t labs[N];
      storeI(labs, lab);
      int first = -1;
      for (int l = 0; l < N; ++l) {
        const int lv = labs[l];
        reg[l] = lv >= 0 && lv < o.regionOfLabelSize ? o.regionOfLabel[lv] : 0;
        if ((work >> l) & 1) {
          if (first < 0) first = reg[l];
          uniform &= reg[l] == first;
        }
      }
    }
    const PacketObject::Region& r0 = o.regions[std::size_t(reg[std::countr_zero(unsigned(work))])];
    V tLo, tScale, tLast, amb, dif, spc, emr, emg, emb;
    I tMax, shinV = n1;
    const float* tables[N];
    if (uniform) {
      tLo = set1(r0.tableLo);
      tScale = set1(r0.tableScale);
      tLast = set1(float(r0.tableSize - 1));
      tMax = set1i(r0.tableSize - 2);
      amb = set1(r0.material.ambient);
      dif = set1(r0.material.diffuse);
      spc = set1(r0.material.specular);
      emr = set1(r0.material.emissive.r);
      emg = set1(r0.material.emissive.g);
      emb = set1(r0.material.emissive.b);
      for (int l = 0; l < N; ++l) tables[l] = reinterpret_cast<const float*>(r0.table);
    } else {
      alignas(64) float f[9][N];
      alignas(64) std::int32_t n[2][N];
      for (int l = 0; l < N; ++l) {
        const PacketObject::Region& rg = o.regions[std::size_t(reg[l])];
        f[0][l] = rg.tableLo;
        f[1][l] = rg.tableScale;
        f[2][l] = float(rg.tableSize - 1);
        f[3][l] = rg.material.ambient;
        f[4][l] = rg.material.diffuse;
        f[5][l] = rg.material.specular;
        f[6][l] = rg.material.emissive.r;
        f[7][l] = rg.material.emissive.g;
        f[8][l] = rg.material.emissive.b;
        n[0][l] = rg.tableSize - 2;
        n[1][l] = int(rg.material.shininess);
        tables[l] = reinterpret_cast<const float*>(rg.table);
      }
      tLo = loadV(f[0]);
      tScale = loadV(f[1]);
      tLast = loadV(f[2]);
      amb = loadV(f[3]);
      dif = loadV(f[4]);
      spc = loadV(f[5]);
      emr = loadV(f[6]);
      emg = loadV(f[7]);
      emb = loadV(f[8]);
      tMax = loadI(n[0]);
      shinV = loadI(n[1]);
    }
    const unsigned shin = unsigned(r0.material.shininess);
    const I x0 = offX(ax), x1 = offX(clampI(iadd(ix, one), n1, nx));
    const I y0 = offY(ay), y1 = offY(clampI(iadd(iy, one), n1, ny));
    const I z0 = offZ(az), z1 = offZ(clampI(iadd(iz, one), n1, nz));
    const I y0z0 = iadd(y0, z0), y1z0 = iadd(y1, z0);
    const I y0z1 = iadd(y0, z1), y1z1 = iadd(y1, z1);
    const auto at = [&](I u, I v) __attribute__((always_inline)) { return gatherVoxel(base, iadd(u, v)); };
    // Voxels (i, i + 1) of a row. With 16-bit voxels one 4-byte load reads both where voxel
    // i + 1 follows voxel i in memory (not across a brick border or the clamped volume edge);
    // only when some working lane is not so does the row take a second load, blended in there.
    const VM adj = icmpeq(iadd(x0, one), x1);
    const bool allAdjacent = ((bits(adj) | ~work) & kAll) == kAll;
    const auto pair = [&](I yz, V& v0, V& v1) __attribute__((always_inline)) {
      if constexpr (sizeof(T) == 2) {
        const I p = gather32<2>(base, iadd(x0, yz));
        if constexpr (std::is_same_v<T, std::int16_t>) {
          v0 = cvt(srai<16>(slli<16>(p)));
          v1 = cvt(srai<16>(p));
        } else {
          v0 = cvt(iand(p, set1i(0xFFFF)));
          v1 = cvt(srli<16>(p));
        }
        if (!allAdjacent) v1 = sel(adj, v1, at(x1, yz));
      } else {
        v0 = at(x0, yz);
        v1 = at(x1, yz);
      }
    };
    V c000, c100, c010, c110, c001, c101, c011, c111;
    // Gradient records where every working lane's cell has all its corners inside the grid
    // (0 <= i <= dims - 2 per axis): there the records hold exactly the differences below.
    const I m1 = set1i(-1);
    const VM inner = mand(mand(mand(icmpgt(ix, m1), icmpgt(nx, ix)), mand(icmpgt(iy, m1), icmpgt(ny, iy))),
                          mand(icmpgt(iz, m1), icmpgt(nz, iz)));
    const bool useRecords = o.records != nullptr && ((bits(inner) | ~work) & kAll) == kAll;
    I R[4][4];  // rows y0z0, y1z0, y0z1, y1z1 (recordRow())
    if (useRecords) {
      recordSamples += unsigned(std::popcount(unsigned(work)));
      recordRow(o.records, iadd(x0, y0z0), iadd(x1, y0z0), allAdjacent, R[0]);
      recordRow(o.records, iadd(x0, y1z0), iadd(x1, y1z0), allAdjacent, R[1]);
      recordRow(o.records, iadd(x0, y0z1), iadd(x1, y0z1), allAdjacent, R[2]);
      recordRow(o.records, iadd(x0, y1z1), iadd(x1, y1z1), allAdjacent, R[3]);
      const auto val = [&](I p) __attribute__((always_inline)) { return o.recordsUnsigned ? lo16u(p) : lo16(p); };
      c000 = val(R[0][0]);
      c100 = val(R[0][2]);
      c010 = val(R[1][0]);
      c110 = val(R[1][2]);
      c001 = val(R[2][0]);
      c101 = val(R[2][2]);
      c011 = val(R[3][0]);
      c111 = val(R[3][2]);
    } else {
      pair(y0z0, c000, c100);
      pair(y1z0, c010, c110);
      pair(y0z1, c001, c101);
      pair(y1z1, c011, c111);
    }
    // detail::value().
    const V c00 = lerp(c000, c100, fx), c10 = lerp(c010, c110, fx);
    const V c01 = lerp(c001, c101, fx), c11 = lerp(c011, c111, fx);
    const V stored = lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz);
    // classifyShade(): physical value, TransferTable::lookup().
    const V value = add(mul(stored, slope), icpt);
    V x = mul(sub(value, tLo), tScale);
    x = zeroUnless(cmpgt(x, zero), x);
    x = sel(cmplt(x, tLast), x, tLast);
    const I ti = imin(cvtt(x), tMax);
    const V tf = sub(x, cvt(ti));
    // Entries ti and ti + 1 of every lane: one 32-byte load per lane, transposed.
    V e[8];
    tableEntries(tables, ti, e);  // e[c]: component c of entry ti (c < 4) and of entry ti + 1 (c >= 4)
    const V alpha = lerp(e[3], e[7], tf);
    const int contrib = work & bits(cmpgt(alpha, zero));
    alphaOut = alpha;
    if (contrib) {
      r = lerp(e[0], e[4], tf);
      g = lerp(e[1], e[5], tf);
      b = lerp(e[2], e[6], tf);
      if (o.shading) {
        V gx, gy, gz;
        if (useRecords) {
          // The corners' voxel central differences, interpolated as below.
          const auto d = [&](int row, int ch) __attribute__((always_inline)) {
            return ch == 0 ? hi16(R[row][0]) : ch == 1 ? lo16(R[row][1]) : hi16(R[row][1]);
          };
          const auto d1 = [&](int row, int ch) __attribute__((always_inline)) {
            return ch == 0 ? hi16(R[row][2]) : ch == 1 ? lo16(R[row][3]) : hi16(R[row][3]);
          };
          const auto axis = [&](int ch) __attribute__((always_inline)) {
            const V e00 = lerp(d(0, ch), d1(0, ch), fx), e10 = lerp(d(1, ch), d1(1, ch), fx);
            const V e01 = lerp(d(2, ch), d1(2, ch), fx), e11 = lerp(d(3, ch), d1(3, ch), fx);
            return lerp(lerp(e00, e10, fy), lerp(e01, e11, fy), fz);
          };
          gx = axis(0);
          gy = axis(1);
          gz = axis(2);
        } else {
          // detail::gradient(): the 24 further voxels.
          const I xm = offX(clampI(isub(ix, one), n1, nx));
          const I x2 = offX(clampI(iadd(ix, two), n1, nx));
          const I ym = offY(clampI(isub(iy, one), n1, ny));
          const I y2 = offY(clampI(iadd(iy, two), n1, ny));
          const I zm = offZ(clampI(isub(iz, one), n1, nz));
          const I z2 = offZ(clampI(iadd(iz, two), n1, nz));
          const V dx00 = lerp(sub(c100, at(xm, y0z0)), sub(at(x2, y0z0), c000), fx);
          const V dx10 = lerp(sub(c110, at(xm, y1z0)), sub(at(x2, y1z0), c010), fx);
          const V dx01 = lerp(sub(c101, at(xm, y0z1)), sub(at(x2, y0z1), c001), fx);
          const V dx11 = lerp(sub(c111, at(xm, y1z1)), sub(at(x2, y1z1), c011), fx);
          gx = lerp(lerp(dx00, dx10, fy), lerp(dx01, dx11, fy), fz);
          // Rows one voxel off in y or z: (i, i + 1) pairs.
          V a0[8], a1[8];
          pair(iadd(ym, z0), a0[0], a1[0]);
          pair(iadd(y2, z0), a0[1], a1[1]);
          pair(iadd(ym, z1), a0[2], a1[2]);
          pair(iadd(y2, z1), a0[3], a1[3]);
          pair(iadd(y0, zm), a0[4], a1[4]);
          pair(iadd(y1, zm), a0[5], a1[5]);
          pair(iadd(y0, z2), a0[6], a1[6]);
          pair(iadd(y1, z2), a0[7], a1[7]);
          const V dy00 = lerp(sub(c010, a0[0]), sub(c110, a1[0]), fx);
          const V dy10 = lerp(sub(a0[1], c000), sub(a1[1], c100), fx);
          const V dy01 = lerp(sub(c011, a0[2]), sub(c111, a1[2]), fx);
          const V dy11 = lerp(sub(a0[3], c001), sub(a1[3], c101), fx);
          gy = lerp(lerp(dy00, dy10, fy), lerp(dy01, dy11, fy), fz);
          const V dz00 = lerp(sub(c001, a0[4]), sub(c101, a1[4]), fx);
          const V dz10 = lerp(sub(c011, a0[5]), sub(c111, a1[5]), fx);
          const V dz01 = lerp(sub(a0[6], c000), sub(a1[6], c100), fx);
          const V dz11 = lerp(sub(a0[7], c010), sub(a1[7], c110), fx);
          gz = lerp(lerp(dz00, dz10, fy), lerp(dz01, dz11, fy), fz);
        }
        // 0.5 * gradient * slope, then gradientToWorld (glm mat3 * vec3).
        const V half = set1(0.5f);
        const V hx = mul(mul(half, gx), slope), hy = mul(mul(half, gy), slope), hz = mul(mul(half, gz), slope);
        const V wx = add(add(mul(set1(M[0][0]), hx), mul(set1(M[1][0]), hy)), mul(set1(M[2][0]), hz));
        const V wy = add(add(mul(set1(M[0][1]), hx), mul(set1(M[1][1]), hy)), mul(set1(M[2][1]), hz));
        const V wz = add(add(mul(set1(M[0][2]), hx), mul(set1(M[1][2]), hy)), mul(set1(M[2][2]), hz));
        // detail::shadeInline().
        const V len = sqrtV(dot3(wx, wy, wz, wx, wy, wz));
        const V cr = add(emr, mul(r, amb)), cg = add(emg, mul(g, amb)), cb = add(emb, mul(b, amb));
        const VM lit = cmpgt(len, set1(1e-6f));
        V fr = cr, fg = cg, fb = cb;  // flat: fully lit diffuse, no highlight
        V sr = cr, sg = cg, sb = cb;  // oriented
        const V inv = div(onef, len);
        V nxv = mul(wx, inv), nyv = mul(wy, inv), nzv = mul(wz, inv);
        V ndv = dot3(nxv, nyv, nzv, tvx, tvy, tvz);
        const VM flip = cmplt(ndv, zero);
        nxv = negIf(flip, nxv);
        nyv = negIf(flip, nyv);
        nzv = negIf(flip, nzv);
        ndv = negIf(flip, ndv);
        ndv = maxV(ndv, zero);  // std::max(0, ndv): NaN -> 0
        for (const FrameLights::L& li : lights) {
          const V ir = set1(li.intensity.r), ig = set1(li.intensity.g), ib = set1(li.intensity.b);
          const V rd = mul(r, dif), gd = mul(g, dif), bd = mul(b, dif);
          fr = add(fr, mul(rd, ir));
          fg = add(fg, mul(gd, ig));
          fb = add(fb, mul(bd, ib));
          V ndl = ndv, ndh = ndv;
          if (!li.headlight) {
            const V lx = set1(li.toLight.x), ly = set1(li.toLight.y), lz = set1(li.toLight.z);
            ndl = maxV(dot3(nxv, nyv, nzv, lx, ly, lz), zero);
            V hxv = add(lx, tvx), hyv = add(ly, tvy), hzv = add(lz, tvz);
            const V is = div(onef, sqrtV(dot3(hxv, hyv, hzv, hxv, hyv, hzv)));
            hxv = mul(hxv, is);
            hyv = mul(hyv, is);
            hzv = mul(hzv, is);
            ndh = maxV(dot3(nxv, nyv, nzv, hxv, hyv, hzv), zero);
          }
          // detail::specularPower() for an integer exponent, lane-wise.
          V pw = onef, pb = ndh;
          if (uniform) {
            // A lane whose base fell below 1e-18 returns 0 (specularPower()); its base is zeroed
            // then, so "still alive" is just !(base < 1e-18) of the current base, no running mask.
            VM alive = cmpnlt(onef, zero);  // every lane
            for (unsigned ex = shin;;) {
              if (ex & 1u) pw = mul(pw, pb);
              ex >>= 1u;
              if (ex == 0u) break;
              alive = cmpnlt(pb, set1(1e-18f));
              pb = zeroUnless(alive, mul(pb, pb));
            }
            pw = zeroUnless(alive, pw);
          } else {
            // Exponents differ per lane: a lane's result is fixed when its loop would return.
            I ev = shinV;
            VM fin = cmplt(onef, zero);
            V res = zero;
            while (true) {
              pw = sel(icmpeq(iand(ev, one), one), mul(pw, pb), pw);
              ev = srli<1>(ev);
              const VM endNow = mandnot(fin, icmpeq(ev, n1));
              res = sel(endNow, pw, res);
              fin = mor(fin, endNow);
              if (bits(fin) == kAll) break;
              fin = mor(fin, cmplt(pb, set1(1e-18f)));  // returns 0
              if (bits(fin) == kAll) break;
              pb = mul(pb, pb);
            }
            pw = res;
          }
          const V spec = zeroUnless(cmpgt(ndh, zero), pw);
          const V dn = mul(dif, ndl), ss = mul(spc, spec);
          sr = add(sr, mul(add(mul(r, dn), ss), ir));
          sg = add(sg, mul(add(mul(g, dn), ss), ig));
          sb = add(sb, mul(add(mul(b, dn), ss), ib));
        }
        r = sel(lit, sr, fr);
        g = sel(lit, sg, fg);
        b = sel(lit, sb, fb);
      }
    }
    return contrib;
  }
};

template <class T>
void run(const PacketObject& o, const PacketRays& rays, const glm::ivec3& brick, const std::uint32_t* queue,
         std::size_t count, PacketCounters& counters, const PacketHooks& hooks) {
  const ObjectKernel<T> K(o);
  Lanes L;
  std::memset(&L, 0, sizeof(L));
  int active = 0;
  std::size_t next = 0;
  const auto fill = [&](int l) {
    while (next < count) {
      const std::uint32_t si = queue[next++];
      const MonoSeg& m = rays.segs[si];
      if (m.k > m.kEnd) continue;
      const ObjectRay& r = rays.objRays[std::size_t(m.pixel) * rays.stride + rays.object];
      L.ox[l] = r.origin.x;
      L.oy[l] = r.origin.y;
      L.oz[l] = r.origin.z;
      L.dx[l] = r.direction.x;
      L.dy[l] = r.direction.y;
      L.dz[l] = r.direction.z;
      L.start(l, rays, m.pixel, m.k, m.kEnd);
      L.seg[l] = si;
      active |= int(1u << l);
      return;
    }
    // No segment left: park the lane on a harmless state (sample 0 of a zero ray: cell 0).
    L.ox[l] = L.oy[l] = L.oz[l] = L.dx[l] = L.dy[l] = L.dz[l] = 0.0f;
    L.k[l] = 0;
    L.kEnd[l] = -1;
  };
  const auto release = [&](int l) {
    glm::vec4& a = rays.acc[L.pixel[l]];
    a = glm::vec4(L.ar[l], L.ag[l], L.ab[l], L.aa[l]);
    active &= ~int(1u << l);
  };
  for (int l = 0; l < N; ++l) fill(l);

  const __m128i bshift = _mm_cvtsi32_si128(o.brickShift);
  const I bx = set1i(brick.x), by = set1i(brick.y), bz = set1i(brick.z);
  const V et = set1(rays.earlyTermination);
  const I ahead = set1i(kPrefetchSteps);

  while (active) {
    ++counters.steps;
    const I k = loadI(L.k);
    const V t = sampleT(k, rays.stepMm);
    // samplePosition(): origin + direction * t.
    const V px = add(loadV(L.ox), mul(loadV(L.dx), t));
    const V py = add(loadV(L.oy), mul(loadV(L.dy), t));
    const V pz = add(loadV(L.oz), mul(loadV(L.dz), t));
    const typename ObjectKernel<T>::Pos q = K.position(px, py, pz);
    const int inBrick = bits(mand(mand(icmpeq(sraV(q.ax, bshift), bx), icmpeq(sraV(q.ay, bshift), by)),
                                  icmpeq(sraV(q.az, bshift), bz))) &
                        active;
    // Lanes whose segment left the brick: on to the next visible brick (place()).
    for (unsigned left = unsigned(active & ~inBrick); left; left &= left - 1) {
      const int l = std::countr_zero(left);
      rays.segs[L.seg[l]].k = L.k[l];
      release(l);
      hooks.leave(hooks.ctx, L.seg[l]);
    }
    // Software prefetch of the voxels of every lane's sample kPrefetchSteps ahead: the brick's
    // rows are in L2 at best, and a step's loads depend on a long chain of arithmetic. Every
    // other step: consecutive samples mostly share their rows' cache lines, and the prefetch's
    // own instructions cost (2% faster over the 8 layout views than every step, docs/performance.md).
    if ((counters.steps & 1u) == 0u) {
      const V ta = sampleT(iadd(k, ahead), rays.stepMm);
      K.prefetch(add(loadV(L.ox), mul(loadV(L.dx), ta)), add(loadV(L.oy), mul(loadV(L.dy), ta)),
                 add(loadV(L.oz), mul(loadV(L.dz), ta)));
    }
    const int work = K.leafVisible(q, inBrick);
    counters.leafSkipped += unsigned(std::popcount(unsigned(inBrick & ~work)));
    int term = 0;
    if (work) {
      ++counters.shadeCalls;
      counters.samples += unsigned(std::popcount(unsigned(work)));
      if (hooks.record)
        for (unsigned w = unsigned(work); w; w &= w - 1) {
          const int l = std::countr_zero(w);
          hooks.record(hooks.ctx, L.pixel[l], L.k[l]);
        }
      V r, g, b, alpha;
      const int contrib = K.shade(q, work, loadV(L.tx), loadV(L.ty), loadV(L.tz), r, g, b, alpha);
      if (contrib) {
        L.composite(contrib, r, g, b, alpha);
        counters.shaded += unsigned(std::popcount(unsigned(contrib)));
        term = contrib & bits(cmpge(loadV(L.aa), et));
        for (unsigned d = unsigned(term); d; d &= d - 1) {
          const int l = std::countr_zero(d);
          rays.done[L.pixel[l]] = 1;
          ++counters.earlyTerminations;
          release(l);
          fill(l);
        }
      }
    }
    // Advance the lanes still in the brick; finished segments make room for queued ones.
    const int advance = inBrick & ~term;
    const I k0 = loadI(L.k);
    const I k1 = isel(fromBits(advance), iadd(k0, set1i(1)), k0);
    storeI(L.k, k1);
    const int ended = advance & bits(icmpgt(k1, loadI(L.kEnd)));
    for (unsigned d = unsigned(ended); d; d &= d - 1) {
      const int l = std::countr_zero(d);
      rays.segs[L.seg[l]].k = L.k[l];
      release(l);
      fill(l);
    }
    for (unsigned d = unsigned(active ^ kAll); d && next < count; d &= d - 1) fill(std::countr_zero(d));
  }
  counters.recordSamples += K.recordSamples;
}

// Per-object rays of the multi kernel's lanes.
struct alignas(64) MultiLanes {
  float ox[8][N], oy[8][N], oz[8][N], dx[8][N], dy[8][N], dz[8][N];  // [object][lane]
};
// One object's step of the multi kernel: positions from the lanes' rays for this object, leaf
// test, shading; returns the contributing lanes (worked: the lanes sampled). `kernel` is the
// object's ObjectKernel<T>, built once per multiPacket() call.
template <class T>
int multiObjectStep(const void* kernel, const MultiLanes& ml, int j, V t, int active, V tvx, V tvy, V tvz, V& r,
                    V& g, V& b, V& alpha, int& worked) {
  const ObjectKernel<T>& K = *static_cast<const ObjectKernel<T>*>(kernel);
  const V px = add(loadV(ml.ox[j]), mul(loadV(ml.dx[j]), t));
  const V py = add(loadV(ml.oy[j]), mul(loadV(ml.dy[j]), t));
  const V pz = add(loadV(ml.oz[j]), mul(loadV(ml.dz[j]), t));
  const typename ObjectKernel<T>::Pos q = K.position(px, py, pz);
  worked = K.leafVisible(q, active);
  if (!worked) return 0;
  return K.shade(q, worked, tvx, tvy, tvz, r, g, b, alpha);
}
using MultiStepFn = int (*)(const void*, const MultiLanes&, int, V, int, V, V, V, V&, V&, V&, V&, int&);
using AnyKernel = std::variant<std::monostate, ObjectKernel<std::uint8_t>, ObjectKernel<std::int16_t>,
                               ObjectKernel<std::uint16_t>, ObjectKernel<float>>;

}  // namespace

void multiPacket(const PacketObject* const* objects, const std::size_t* objectIndex, int objectCount,
                 const PacketRays& rays, const MultiSeg* segs, std::size_t count, PacketCounters* counters,
                 const PacketHooks& hooks) {
  AnyKernel kernels[8];
  const void* kernel[8];
  MultiStepFn fns[8];
  for (int j = 0; j < objectCount; ++j)
    visitVoxelType(objects[j]->type, [&](auto tag) {
      using T = decltype(tag);
      kernel[j] = &kernels[j].template emplace<ObjectKernel<T>>(*objects[j]);
      fns[j] = &multiObjectStep<T>;
    });
  Lanes L;
  MultiLanes ml;
  std::memset(&L, 0, sizeof(L));
  std::memset(&ml, 0, sizeof(ml));
  int active = 0;
  std::size_t next = 0;
  const auto fill = [&](int l) {
    if (next < count) {
      const MultiSeg& m = segs[next];
      L.seg[l] = std::uint32_t(next++);
      for (int j = 0; j < objectCount; ++j) {
        const ObjectRay& r = rays.objRays[std::size_t(m.pixel) * rays.stride + objectIndex[j]];
        ml.ox[j][l] = r.origin.x;
        ml.oy[j][l] = r.origin.y;
        ml.oz[j][l] = r.origin.z;
        ml.dx[j][l] = r.direction.x;
        ml.dy[j][l] = r.direction.y;
        ml.dz[j][l] = r.direction.z;
      }
      L.start(l, rays, m.pixel, m.kBegin, m.kEnd);
      active |= int(1u << l);
      return;
    }
    for (int j = 0; j < objectCount; ++j) ml.ox[j][l] = ml.oy[j][l] = ml.oz[j][l] = ml.dx[j][l] = ml.dy[j][l] = ml.dz[j][l] = 0.0f;
    L.k[l] = 0;
    L.kEnd[l] = -1;
  };
  const auto release = [&](int l) {
    rays.acc[L.pixel[l]] = glm::vec4(L.ar[l], L.ag[l], L.ab[l], L.aa[l]);
    active &= ~int(1u << l);
  };
  for (int l = 0; l < N; ++l) fill(l);
  const V et = set1(rays.earlyTermination);
  while (active) {
    const I k = loadI(L.k);
    const V t = sampleT(k, rays.stepMm);
    const V tvx = loadV(L.tx), tvy = loadV(L.ty), tvz = loadV(L.tz);
    int any = 0;
    for (int j = 0; j < objectCount; ++j) {
      V r, g, b, alpha;
      int worked = 0;
      const int contrib = fns[j](kernel[j], ml, j, t, active, tvx, tvy, tvz, r, g, b, alpha, worked);
      counters[j].leafSkipped += unsigned(std::popcount(unsigned(active & ~worked)));
      counters[j].samples += unsigned(std::popcount(unsigned(worked)));
      if (hooks.recordObject)
        for (unsigned w = unsigned(worked); w; w &= w - 1) {
          const int l = std::countr_zero(w);
          hooks.recordObject(hooks.ctx, L.pixel[l], objectIndex[j], L.k[l]);
        }
      if (!contrib) continue;
      any |= contrib;
      counters[j].shaded += unsigned(std::popcount(unsigned(contrib)));
      L.composite(contrib, r, g, b, alpha);
    }
    // Early ray termination after every object at the sample, on rays that got a contribution.
    const int term = any & bits(cmpge(loadV(L.aa), et));
    for (unsigned d = unsigned(term); d; d &= d - 1) {
      const int l = std::countr_zero(d);
      rays.done[L.pixel[l]] = 1;
      ++counters[0].earlyTerminations;
      release(l);
      fill(l);
    }
    const int advance = active & ~term;
    const I k0 = loadI(L.k);
    const I k1 = isel(fromBits(advance), iadd(k0, set1i(1)), k0);
    storeI(L.k, k1);
    const int ended = advance & bits(icmpgt(k1, loadI(L.kEnd)));
    for (unsigned d = unsigned(ended); d; d &= d - 1) {
      const int l = std::countr_zero(d);
      release(l);
      fill(l);
    }
  }
  for (int j = 0; j < objectCount; ++j)
    visitVoxelType(objects[j]->type, [&](auto tag) {
      counters[j].recordSamples += static_cast<const ObjectKernel<decltype(tag)>*>(kernel[j])->recordSamples;
    });
}

void monoPacketBrick(const PacketObject& o, const PacketRays& rays, const glm::ivec3& brick,
                     const std::uint32_t* queue, std::size_t count, PacketCounters& counters,
                     const PacketHooks& hooks) {
  visitVoxelType(o.type, [&](auto tag) { run<decltype(tag)>(o, rays, brick, queue, count, counters, hooks); });
}

void shadeBound(const PacketObject& o, const BoundCase& c, BoundCounts& out) {
  const ObjectKernel<std::int16_t> K(o);
  Lanes L;
  std::memset(&L, 0, sizeof(L));
  const int work = c.workLanes <= 0 || c.workLanes >= N ? kAll : int((std::uint64_t(1) << c.workLanes) - 1);
  std::uint64_t shaded = 0, steps = 0;
  float sink = 0.0f;
  // One step: the sample at t of every lane, shaded and composited.
  const auto step = [&](float t) __attribute__((always_inline)) {
    const V tv = set1(t);
    const V px = add(loadV(L.ox), mul(loadV(L.dx), tv));
    const V py = add(loadV(L.oy), mul(loadV(L.dy), tv));
    const V pz = add(loadV(L.oz), mul(loadV(L.dz), tv));
    const auto q = K.position(px, py, pz);
    V r, g, b, alpha;
    const int contrib = K.shade(q, work, loadV(L.tx), loadV(L.ty), loadV(L.tz), r, g, b, alpha);
    if (contrib) L.composite(contrib, r, g, b, alpha);  // as run() does
    shaded += unsigned(std::popcount(unsigned(contrib)));
    ++steps;
  };
  const auto drain = [&] {  // keeps the accumulators alive and far from saturation
    sink += L.ar[0] + L.aa[N - 1];
    std::memset(L.ar, 0, sizeof(L.ar));
    std::memset(L.ag, 0, sizeof(L.ag));
    std::memset(L.ab, 0, sizeof(L.ab));
    std::memset(L.aa, 0, sizeof(L.aa));
  };
  const auto t0 = std::chrono::steady_clock::now();
  if (!c.streaming) {
    // Rays along (1, 0.31, 0.17), origins spread over y and z, 21 samples 0.9 voxel apart: every
    // position stays inside the first 32^3 brick.
    const float n = std::sqrt(1.0f + 0.31f * 0.31f + 0.17f * 0.17f);
    for (int l = 0; l < N; ++l) {
      L.ox[l] = 2.25f;
      L.oy[l] = 2.0f + 0.73f * float(l % 8);
      L.oz[l] = 2.0f + 1.37f * float(l / 8);
      L.dx[l] = 1.0f / n;
      L.dy[l] = 0.31f / n;
      L.dz[l] = 0.17f / n;
      L.tx[l] = -L.dx[l];
      L.ty[l] = -L.dy[l];
      L.tz[l] = -L.dz[l];
    }
    int k = 0;
    for (std::uint64_t s = 0; s < c.steps; ++s) {
      step(0.9f * float(k));
      if (++k == 21) {
        k = 0;
        drain();
      }
    }
  } else {
    for (int l = 0; l < N; ++l) {
      L.dx[l] = 1.0f;
      L.tx[l] = -1.0f;
    }
    for (int bz = 0; bz < c.bricks.z; ++bz)
      for (int by = 0; by < c.bricks.y; ++by)
        for (int bx = 0; bx < c.bricks.x; ++bx)
          for (int batch = 0; batch < 1024 / N; ++batch) {
            for (int l = 0; l < N; ++l) {
              const int ray = batch * N + l;
              L.ox[l] = float(32 * bx) + 0.3f;
              // 1024 rays over the brick's face, every cell interior (records) in the last brick too.
              L.oy[l] = float(32 * by) + float(ray % 32) * 0.96875f + 0.4f;
              L.oz[l] = float(32 * bz) + float(ray / 32) * 0.96875f + 0.45f;
            }
            for (int k = 0; k < 31; ++k) {
              if (c.prefetch && (k & 1) == 0) {
                const V ta = set1(0.98f * float(k + kPrefetchSteps));
                K.prefetch(add(loadV(L.ox), mul(loadV(L.dx), ta)), loadV(L.oy), loadV(L.oz));
              }
              step(0.98f * float(k));
            }
            drain();
          }
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  drain();
  out.steps = steps;
  out.shaded = shaded;
  out.recordSamples = K.recordSamples;
  out.sink = sink;
}
