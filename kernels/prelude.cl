// sdflang kernel prelude: the lane type, attributes and small vector helpers.
//
// Conventions of every file in kernels/: right-handed, y up, every primitive centred on the
// origin; a point is passed as separate lane coordinates (x, y[, z]) first, then the shape's
// parameters as uniform floats. One comment line per function says what it is and ends with
// *exact* or *bound* where it returns a distance.
//
// Build options (set by sdflang/opencl/runtime.py):
//   LANES      1, 8 or 16: the lane type VT is float, float8 or float16; scene code is written
//              once against VT, so the same source serves the packet tracer and the evaluator.
//              The runtime takes the device's native float vector width (16 with AVX-512, 8
//              with AVX2): wider vectors than the registers are passed to builtins in memory.
//   SDF_TARGET_FIX  on x86-64 PoCL: give our functions the target feature of PoCL's builtin
//              library so that sqrt/fma/floor... inline instead of becoming calls.

#ifndef LANES
#define LANES 16
#endif

#ifdef SDF_TARGET_FIX
#define SDF_TARGET __attribute__((target("clwb")))
#else
#define SDF_TARGET
#endif

#define FN static inline __attribute__((always_inline)) SDF_TARGET
// kernels: force 512-bit code, or LLVM may split float16 into two halves
#if defined(__clang__) && LANES == 16
#define SDF_KERNEL __attribute__((min_vector_width(512))) SDF_TARGET
#else
#define SDF_KERNEL SDF_TARGET
#endif

#if LANES == 1
typedef float VT;
typedef int VI;
typedef uint VU;
// a mask: all bits set where the condition holds (as vector comparisons give)
#define VM(c) (-(int)(c))
#define VSEL(a, b, m) ((m) ? (b) : (a))
#define VANY(m) ((m) != 0)
#define VCONVF(x) ((float)(x))
#define VCONVI(x) ((int)(x))
#define VASU(x) as_uint(x)
#else
#if LANES == 16
typedef float16 VT;
typedef int16 VI;
typedef uint16 VU;
#define VIOTA ((int16)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15))
#define VCONVF(x) convert_float16(x)
#define VCONVI(x) convert_int16(x)
#define VASU(x) as_uint16(x)
#define VLOADN(p) vload16(0, (p))
#define VSTOREN(v, p) vstore16((v), 0, (p))
#elif LANES == 8
typedef float8 VT;
typedef int8 VI;
typedef uint8 VU;
#define VIOTA ((int8)(0, 1, 2, 3, 4, 5, 6, 7))
#define VCONVF(x) convert_float8(x)
#define VCONVI(x) convert_int8(x)
#define VASU(x) as_uint8(x)
#define VLOADN(p) vload8(0, (p))
#define VSTOREN(v, p) vstore8((v), 0, (p))
#else
#error "LANES is 1, 8 or 16"
#endif
#define VM(c) (c)
// select(a, b, m): b where m (all bits set), else a; one blend instruction
#define VSEL(a, b, m) select((a), (b), (m))
#if defined(__has_builtin)
#if __has_builtin(__builtin_reduce_or)
#define VANY(m) (__builtin_reduce_or(m) < 0)
#endif
#endif
#ifndef VANY
#define VANY(m) any(m)
#endif
#endif

// the sum of a value's lanes
FN float vsum(VT v) {
#if LANES == 1
    return v;
#elif LANES == 16
    float8 h = v.lo + v.hi;
    float4 q = h.lo + h.hi;
    return q.x + q.y + q.z + q.w;
#else
    float4 q = v.lo + v.hi;
    return q.x + q.y + q.z + q.w;
#endif
}

// floor as the compiler's own (one rounding instruction on x86; PoCL's library floor, a macro
// of its own, is a truncation and a fix-up, seven): the same values
#if defined(__has_builtin)
#if __has_builtin(__builtin_elementwise_floor)
#undef floor
#define floor(x) __builtin_elementwise_floor(x)
#endif
#endif

// min/max as comparisons: one instruction, no NaN bookkeeping (fmin/fmax keep it)
FN VT vmin(VT a, VT b) { return VSEL(b, a, a < b); }
FN VT vmax(VT a, VT b) { return VSEL(b, a, a > b); }
FN VT vclamp(VT x, float lo, float hi) { return vmin(vmax(x, (VT)(lo)), (VT)(hi)); }
FN VT vclampv(VT x, VT lo, VT hi) { return vmin(vmax(x, lo), hi); }
FN VT vlen2(VT x, VT y) { return sqrt(x * x + y * y); }
FN VT vlen3(VT x, VT y, VT z) { return sqrt(x * x + y * y + z * z); }
// mod(x, c) = x - c*floor(x/c): floor-based, as GLSL (not C's fmod)
FN VT vmod(VT x, float c) { return x - c * floor(x * (1.0f / c)); }
// the contract's mix: b + (a - b)*h written out (OpenCL's mix() may be off by 1e-3)
FN VT vmix(VT a, VT b, VT t) { return a + (b - a) * t; }

// what every scene function takes: the uniform buffer and the tape (kernels/tape.cl; the
// generated straight-line code does not read T)
#define SCENE_PARAMS constant float *U, global const float *restrict T
#define SCENE_ARGS U, T
// U[U_CONTRACT] != 0 (the eval kernels): every shape's distance is the contract's own; else (the
// tracer) a group whose shapes are only bounds is raised to its box distance outside its box
// (U_CONTRACT and the other U_* offsets precede this file: sdflang/opencl/layout.py)
