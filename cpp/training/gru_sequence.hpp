// A GRU over whole sequences, forward and backward, for teacher-forced training on the CPU.
//
// torch.nn.GRU's gate order and equations (r, z, n), one layer, h_0 = 0, with the gradients on
// the input and on every weight. Sequences advance together in blocks of kBlock, one per SIMD
// lane, so that every loop runs over them innermost and no per-tick framework call is paid
// (ATen's CPU GRU pays about a dozen per tick forward and more backward:
// bench/results/training_speed.md). A block is kPack vectors wide, so that each weight, loaded
// once, serves kPack multiply-adds: a GRU-64's W_hh (48 KB) does not fit a 32 KB L1 cache.
//
// Float arithmetic here need not match any other code bit for bit (it trains weights; the
// emulator and the csim are what must agree), so this header is compiled with contraction
// and a polynomial exp; tests compare it with torch.nn.GRU to float rounding.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <thread>
#include <vector>

namespace spill_hls::training {

/// Each kernel is built for x86-64-v3 (AVX2 + FMA) and for the baseline, picked when the module
/// loads; SPILL_HLS_NO_CLONES builds only for the compiler's target (to check the baseline path).
#if defined(SPILL_HLS_NO_CLONES)
#define SPILL_HLS_KERNEL __attribute__((flatten))
#else
#define SPILL_HLS_KERNEL __attribute__((target_clones("arch=x86-64-v3", "default"), flatten))
#endif

/// kLanes floats (GCC/Clang vector extension: AVX on an AVX2 machine, two SSE halves on the
/// x86-64 baseline), kPack of them per block of kBlock sequences.
constexpr int kLanes = 8;
constexpr int kPack = 2;
constexpr int64_t kBlock = kLanes * kPack;
typedef float v8f __attribute__((vector_size(4 * kLanes)));
typedef int32_t v8i __attribute__((vector_size(4 * kLanes)));
/// The same in memory that numpy allocated (aligned to its float only).
typedef float v8u __attribute__((vector_size(4 * kLanes), aligned(4)));

/// n values for each sequence of a block (n x kPack vectors, value i of sequence l at vector
/// i * kPack + l / kLanes, lane l % kLanes), in memory aligned to a float only.
class LaneBuffer {
  public:
    explicit LaneBuffer(int64_t n) : f_(static_cast<size_t>(n * kBlock)) {}
    v8u* data() { return reinterpret_cast<v8u*>(f_.data()); }
    v8u& operator[](int64_t i) { return data()[i]; }
    void zero() { std::fill(f_.begin(), f_.end(), 0.0f); }

  private:
    std::vector<float> f_;
};

inline v8f splat(float x) { return v8f{} + x; }

/// exp(x) to about 2 ulp on [-87, 88], lane by lane and branch-free (Cephes expf).
inline v8f fast_exp(v8f x) {
    x = x < -87.0f ? splat(-87.0f) : x;
    x = x > 88.0f ? splat(88.0f) : x;
    const v8f magic = splat(12582912.0f);  // 1.5 * 2^23: adding it rounds to the nearest integer
    const v8f n = (x * 1.44269504f + magic) - magic;
    v8f r = x - n * 0.693145752f;  // Cody-Waite: ln 2 in two parts
    r = r - n * 1.42860677e-6f;
    v8f p = splat(1.98756912e-4f);  // exp(r) on [-ln2/2, ln2/2], degree 6
    p = p * r + 1.39819995e-3f;
    p = p * r + 8.33345205e-3f;
    p = p * r + 4.16657962e-2f;
    p = p * r + 1.66666657e-1f;
    p = p * r + 5.00000012e-1f;
    p = p * r * r + r + 1.0f;
    const v8i e = (__builtin_convertvector(n, v8i) + 127) << 23;
    return p * reinterpret_cast<const v8f&>(e);
}

inline v8f sigmoid(v8f x) { return 1.0f / (1.0f + fast_exp(-x)); }
/// tanh(x) = 1 - 2 / (1 + exp(2x)): no cancellation for large |x|, about 1e-7 absolute near 0.
inline v8f fast_tanh(v8f x) { return 1.0f - 2.0f / (1.0f + fast_exp(2.0f * x)); }

/// Sizes of one call: B sequences of T ticks, I inputs, H hidden units.
struct GruShape {
    int64_t B, T, I, H;
};

/// torch.nn.GRU's parameters of one layer: w_ih (3H, I), w_hh (3H, H), b_ih and b_hh (3H).
struct GruWeights {
    const float *w_ih, *w_hh, *b_ih, *b_hh;
};

/// Their gradients, same shapes.
struct GruGrads {
    float *w_ih, *w_hh, *b_ih, *b_hh;
};

/// Blocks of kBlock sequences in B (the last one padded with zeros).
inline int64_t gru_blocks(const GruShape& s) { return (s.B + kBlock - 1) / kBlock; }

/// Floats of the forward's cache: per block and tick, r, z, n, the recurrent part of n's
/// pre-activation (W_hn h + b_hn) and h, each H values per sequence.
inline int64_t gru_cache_size(const GruShape& s) { return gru_blocks(s) * s.T * 5 * s.H * kBlock; }

/// y[j] = init[j] + sum_k a[j * a_row + k * a_col] x[k] for j < m, k < n, for every sequence of
/// a block; four rows at a time, so that four independent accumulator chains hide the
/// multiply-add latency, and each weight serves the kPack vectors of a block.
inline void block_matvec(int64_t m, int64_t n, const float* a, int64_t a_row, int64_t a_col, const v8u* x,
                         const v8u* init, v8u* y) {
    constexpr int P = kPack;
    int64_t j = 0;
    for (; j + 4 <= m; j += 4) {
        v8f acc[4][P];
        for (int q = 0; q < 4; ++q)
            for (int p = 0; p < P; ++p) acc[q][p] = init[(j + q) * P + p];
        const float* a0 = a + j * a_row;
        for (int64_t k = 0; k < n; ++k) {
            v8f xk[P];
            for (int p = 0; p < P; ++p) xk[p] = x[k * P + p];
            const float* ak = a0 + k * a_col;
            for (int q = 0; q < 4; ++q) {
                const float w = ak[q * a_row];
                for (int p = 0; p < P; ++p) acc[q][p] += w * xk[p];
            }
        }
        for (int q = 0; q < 4; ++q)
            for (int p = 0; p < P; ++p) y[(j + q) * P + p] = acc[q][p];
    }
    for (; j < m; ++j)
        for (int p = 0; p < P; ++p) {
            v8f acc = init[j * P + p];
            for (int64_t k = 0; k < n; ++k) acc += a[j * a_row + k * a_col] * x[k * P + p];
            y[j * P + p] = acc;
        }
}

/// acc[j * n + k] += sum_c u[c * m + j] v[c * n + k] for each sequence of a block, over C ticks:
/// the weight gradient of a chunk of ticks, summed in registers (2 x 4 tiles) before memory is
/// touched. Indices count values per sequence, as in LaneBuffer.
inline void block_outer_chunk(int64_t C, int64_t m, int64_t n, const v8u* u, const v8u* v, v8u* acc) {
    constexpr int P = kPack;
    for (int p = 0; p < P; ++p) {
        int64_t j = 0;
        for (; j + 2 <= m; j += 2) {
            int64_t k = 0;
            for (; k + 4 <= n; k += 4) {
                v8f a0{}, a1{}, a2{}, a3{}, b0{}, b1{}, b2{}, b3{};
                for (int64_t c = 0; c < C; ++c) {
                    const v8f u0 = u[(c * m + j) * P + p], u1 = u[(c * m + j + 1) * P + p];
                    const v8u* vc = v + (c * n + k) * P + p;
                    const v8f v0 = vc[0], v1 = vc[P], v2 = vc[2 * P], v3 = vc[3 * P];
                    a0 += u0 * v0, a1 += u0 * v1, a2 += u0 * v2, a3 += u0 * v3;
                    b0 += u1 * v0, b1 += u1 * v1, b2 += u1 * v2, b3 += u1 * v3;
                }
                v8u* r0 = acc + (j * n + k) * P + p;
                v8u* r1 = r0 + n * P;
                r0[0] += a0, r0[P] += a1, r0[2 * P] += a2, r0[3 * P] += a3;
                r1[0] += b0, r1[P] += b1, r1[2 * P] += b2, r1[3 * P] += b3;
            }
            for (; k < n; ++k)
                for (int64_t c = 0; c < C; ++c)
                    for (int64_t q = j; q < j + 2; ++q)
                        acc[(q * n + k) * P + p] += u[(c * m + q) * P + p] * v[(c * n + k) * P + p];
        }
        for (; j < m; ++j)
            for (int64_t k = 0; k < n; ++k)
                for (int64_t c = 0; c < C; ++c)
                    acc[(j * n + k) * P + p] += u[(c * m + j) * P + p] * v[(c * n + k) * P + p];
    }
}

/// Sum over the sequences of each per-sequence gradient into out (n values).
inline void reduce_block(int64_t n, const v8u* acc, float* out) {
    for (int64_t i = 0; i < n; ++i) {
        float sum = 0.0f;
        for (int p = 0; p < kPack; ++p)
            for (int l = 0; l < kLanes; ++l) sum += acc[i * kPack + p][l];
        out[i] = sum;
    }
}

/// Tick t of the block at b0 from a (B, T, n) array (sequences past B stay as they are: zero).
inline void gather_tick(const float* src, int64_t b0, int64_t seqs, int64_t t, int64_t T, int64_t n,
                        v8u* dst) {
    for (int64_t l = 0; l < seqs; ++l) {
        const float* row = src + ((b0 + l) * T + t) * n;
        for (int64_t k = 0; k < n; ++k) dst[k * kPack + l / kLanes][l % kLanes] = row[k];
    }
}

/// Tick t of the block at b0 into a (B, T, n) array.
inline void scatter_tick(const v8u* src, int64_t b0, int64_t seqs, int64_t t, int64_t T, int64_t n,
                         float* dst) {
    for (int64_t l = 0; l < seqs; ++l) {
        float* row = dst + ((b0 + l) * T + t) * n;
        for (int64_t k = 0; k < n; ++k) row[k] = src[k * kPack + l / kLanes][l % kLanes];
    }
}

/// Ticks whose weight-gradient terms are summed together (block_outer_chunk).
constexpr int64_t kChunk = 16;

/// The forward over blocks [blk0, blk1) (one thread's share).
SPILL_HLS_KERNEL inline void gru_forward_blocks(const GruShape& s, const float* x, const GruWeights& w,
                                                float* hs, float* cache, int64_t blk0, int64_t blk1) {
    const int64_t H = s.H, G = 3 * H, HP = H * kPack;  // HP: vectors of H values per sequence
    LaneBuffer h(H), xt(s.I), g(G), gh(G), b_ih(G), b_hh(G);
    for (int64_t j = 0; j < G * kPack; ++j)
        b_ih[j] = splat(w.b_ih[j / kPack]), b_hh[j] = splat(w.b_hh[j / kPack]);
    for (int64_t blk = blk0; blk < blk1; ++blk) {
        const int64_t b0 = blk * kBlock, seqs = std::min(kBlock, s.B - b0);
        h.zero();
        xt.zero();  // sequences past B stay zero
        for (int64_t t = 0; t < s.T; ++t) {
            v8u* c = reinterpret_cast<v8u*>(cache) + (blk * s.T + t) * 5 * HP;
            gather_tick(x, b0, seqs, t, s.T, s.I, xt.data());
            block_matvec(G, s.I, w.w_ih, s.I, 1, xt.data(), b_ih.data(), g.data());  // W_ih x + b_ih
            block_matvec(G, H, w.w_hh, H, 1, h.data(), b_hh.data(), gh.data());      // W_hh h + b_hh
            for (int64_t i = 0; i < HP; ++i) {
                const v8f r = sigmoid(g[i] + gh[i]);
                const v8f z = sigmoid(g[HP + i] + gh[HP + i]);
                const v8f n = fast_tanh(g[2 * HP + i] + r * gh[2 * HP + i]);
                h[i] = (1.0f - z) * n + z * h[i];
                c[i] = r, c[HP + i] = z, c[2 * HP + i] = n, c[3 * HP + i] = gh[2 * HP + i],
                c[4 * HP + i] = h[i];
            }
            scatter_tick(h.data(), b0, seqs, t, s.T, H, hs);
        }
    }
}

/// Per-sequence weight-gradient sums of one thread's blocks.
struct BlockGrads {
    LaneBuffer w_ih, w_hh, b_ih, b_hh;
    explicit BlockGrads(const GruShape& s)
        : w_ih(3 * s.H * s.I), w_hh(3 * s.H * s.H), b_ih(3 * s.H), b_hh(3 * s.H) {}
};

/// The backward over blocks [blk0, blk1): dx for their sequences, their weight gradients into acc.
SPILL_HLS_KERNEL inline void gru_backward_blocks(const GruShape& s, const float* dhs, const float* x,
                                                 const float* cache, const GruWeights& w, float* dx,
                                                 BlockGrads& acc, int64_t blk0, int64_t blk1) {
    const int64_t H = s.H, G = 3 * H, I = s.I, HP = H * kPack;
    LaneBuffer dh(H), carry(H), d(H), dxt(I), zero(std::max(H, I)), dgi(G);
    LaneBuffer dgh(kChunk * G), prev(kChunk * H), xt(kChunk * I), gi(kChunk * G);  // a chunk of ticks
    for (int64_t blk = blk0; blk < blk1; ++blk) {
        const int64_t b0 = blk * kBlock, seqs = std::min(kBlock, s.B - b0);
        dh.zero();
        d.zero();  // sequences past B stay zero: no gradient flows there
        xt.zero();
        int64_t filled = 0;
        for (int64_t t = s.T - 1; t >= 0; --t) {
            const v8u* c = reinterpret_cast<const v8u*>(cache) + (blk * s.T + t) * 5 * HP;
            v8u* u = dgh.data() + filled * G * kPack;
            v8u* hp = prev.data() + filled * HP;
            gather_tick(dhs, b0, seqs, t, s.T, H, d.data());
            gather_tick(x, b0, seqs, t, s.T, I, xt.data() + filled * I * kPack);
            for (int64_t i = 0; i < HP; ++i) hp[i] = t > 0 ? v8f(c[i - HP]) : v8f{};  // h_{t-1}
            for (int64_t i = 0; i < HP; ++i) {
                const v8f r = c[i], z = c[HP + i], n = c[2 * HP + i], ghn = c[3 * HP + i];
                const v8f dt = dh[i] + d[i];
                const v8f dan = dt * (1.0f - z) * (1.0f - n * n);
                const v8f daz = dt * (hp[i] - n) * z * (1.0f - z);
                const v8f dar = dan * ghn * r * (1.0f - r);
                dgi[i] = dar, dgi[HP + i] = daz, dgi[2 * HP + i] = dan;
                u[i] = dar, u[HP + i] = daz, u[2 * HP + i] = dan * r;
                carry[i] = dt * z;
            }
            std::copy(dgi.data(), dgi.data() + G * kPack, gi.data() + filled * G * kPack);
            for (int64_t j = 0; j < G * kPack; ++j) acc.b_hh[j] += u[j], acc.b_ih[j] += dgi[j];
            block_matvec(I, G, w.w_ih, 1, I, dgi.data(), zero.data(), dxt.data());  // dx = W_ih^T dgi
            scatter_tick(dxt.data(), b0, seqs, t, s.T, I, dx);
            block_matvec(H, G, w.w_hh, 1, H, u, carry.data(), dh.data());  // z dh + W_hh^T dgh
            if (++filled == kChunk || t == 0) {
                block_outer_chunk(filled, G, H, dgh.data(), prev.data(), acc.w_hh.data());  // dgh h_{t-1}^T
                block_outer_chunk(filled, G, I, gi.data(), xt.data(), acc.w_ih.data());     // dgi x_t^T
                filled = 0;
            }
        }
    }
}

/// The first block of thread i of n.
inline int64_t first_block(const GruShape& s, int i, int n) { return gru_blocks(s) * i / n; }

inline int thread_count(const GruShape& s, int threads) {
    return static_cast<int>(std::max<int64_t>(1, std::min<int64_t>(threads, gru_blocks(s))));
}

/// Forward from h_0 = 0. x (B, T, I) -> hs (B, T, H) and the cache for the backward
/// (gru_cache_size floats, an internal layout); the blocks split over `threads` threads.
inline void gru_forward(const GruShape& s, const float* x, const GruWeights& w, float* hs, float* cache,
                        int threads = 1) {
    const int n = thread_count(s, threads);
    std::vector<std::thread> pool;
    for (int i = 1; i < n; ++i)
        pool.emplace_back(gru_forward_blocks, std::cref(s), x, std::cref(w), hs, cache, first_block(s, i, n),
                          first_block(s, i + 1, n));
    gru_forward_blocks(s, x, w, hs, cache, 0, first_block(s, 1, n));
    for (auto& th : pool) th.join();
}

/// Backward through the whole sequences. dhs (B, T, H): the loss's gradient on every output;
/// x and the cache as the forward had them. Writes dx (B, T, I) and the weights' gradients.
inline void gru_backward(const GruShape& s, const float* dhs, const float* x, const float* cache,
                         const GruWeights& w, float* dx, const GruGrads& grad, int threads = 1) {
    const int n = thread_count(s, threads);
    std::vector<BlockGrads> acc;
    for (int i = 0; i < n; ++i) acc.emplace_back(s);
    std::vector<std::thread> pool;
    for (int i = 1; i < n; ++i)
        pool.emplace_back(gru_backward_blocks, std::cref(s), dhs, x, cache, std::cref(w), dx,
                          std::ref(acc[i]), first_block(s, i, n), first_block(s, i + 1, n));
    gru_backward_blocks(s, dhs, x, cache, w, dx, acc[0], 0, first_block(s, 1, n));
    for (auto& th : pool) th.join();
    const int64_t G = 3 * s.H, P = kPack;
    for (int i = 1; i < n; ++i) {  // a fixed order: the sums do not depend on thread timing
        for (int64_t j = 0; j < G * s.I * P; ++j) acc[0].w_ih[j] += acc[i].w_ih[j];
        for (int64_t j = 0; j < G * s.H * P; ++j) acc[0].w_hh[j] += acc[i].w_hh[j];
        for (int64_t j = 0; j < G * P; ++j)
            acc[0].b_ih[j] += acc[i].b_ih[j], acc[0].b_hh[j] += acc[i].b_hh[j];
    }
    reduce_block(G * s.I, acc[0].w_ih.data(), grad.w_ih);
    reduce_block(G * s.H, acc[0].w_hh.data(), grad.w_hh);
    reduce_block(G, acc[0].b_ih.data(), grad.b_ih);
    reduce_block(G, acc[0].b_hh.data(), grad.b_hh);
}

}  // namespace spill_hls::training
