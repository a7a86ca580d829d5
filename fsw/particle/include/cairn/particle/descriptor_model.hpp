#pragma once
// The class-based descriptor model of seed 004 (../shared/spec/related-seed-systems.md §4.2.3, "the digest"): a
// landmark is a class whose examples are the descriptors of its detections; the model is their mean d̄ and the
// per-element variance s² (elements taken as independent), kept by Welford's running update (digest §4.4).
// A detection d is compared by
//   L = Σ_k (d_k − d̄_k)² / max(s_k², s_min²)     (Eq. 4.2, squared Mahalanobis over the diagonal S)
// once the class has `mahalanobis_min_examples` examples, and by the squared Euclidean distance
//   E = Σ_k (d_k − d̄_k)²                         (Eq. 4.1)
// before (a class of one or two views has no usable variance). The floor s_min² keeps the near-zero variances of
// a few examples from dominating L (digest §4.4).
//
// Storage is a flat float block of descriptor_stride(dim) values per model: [n, d̄_1..d̄_dim, M2_1..M2_dim]
// (M2: Welford's sum of squared deviations), so the particle filter holds the models in arrays sized at init.
#include <cmath>
#include <span>

namespace cairn::particle {

inline constexpr int kMaxDescriptorDim = 128;  // SIFT's length

struct DescriptorSettings {
  int dim = 0;                      // 0: detections carry no descriptor (association by geometry alone)
  double euclidean_max = 0.15;      // E accepted below this (Eq. 4.1)
  double mahalanobis_max = 183.0;   // L accepted below this (Eq. 4.2)
  double variance_floor = 1e-3;     // s_min²
  int mahalanobis_min_examples = 3; // fewer examples: Euclidean
};

[[nodiscard]] constexpr int descriptor_stride(int dim) noexcept { return 1 + 2 * dim; }

// The Wilson–Hilferty approximation of the χ² quantile with `dof` degrees of freedom at the standard-normal
// quantile z (digest §4.4: the threshold of L under the independence model; 99.9 % is z = 3.090).
[[nodiscard]] inline double chi2_quantile_wilson_hilferty(int dof, double z) noexcept {
  const double k = static_cast<double>(dof);
  const double a = 2.0 / (9.0 * k);
  const double c = 1.0 - a + z * std::sqrt(a);
  return k * c * c * c;
}

// A model of one example.
inline void descriptor_start(std::span<float> model, std::span<const float> d) noexcept {
  const std::size_t dim = d.size();
  model[0] = 1.0F;
  for (std::size_t k = 0; k < dim; ++k) {
    model[1 + k] = d[k];
    model[1 + dim + k] = 0.0F;
  }
}

// Welford's update with one more example.
inline void descriptor_add(std::span<float> model, std::span<const float> d) noexcept {
  const std::size_t dim = d.size();
  const float n = model[0] + 1.0F;
  model[0] = n;
  for (std::size_t k = 0; k < dim; ++k) {
    const float delta = d[k] - model[1 + k];
    model[1 + k] += delta / n;
    model[1 + dim + k] += delta * (d[k] - model[1 + k]);
  }
}

[[nodiscard]] inline int descriptor_examples(std::span<const float> model) noexcept {
  return static_cast<int>(model[0]);
}

// The unbiased variance of element k (M2 / (n − 1)); 0 for one example.
[[nodiscard]] inline double descriptor_variance(std::span<const float> model, int k) noexcept {
  const std::size_t dim = (model.size() - 1) / 2;
  const double n = model[0];
  return n > 1.0 ? static_cast<double>(model[1 + dim + static_cast<std::size_t>(k)]) / (n - 1.0) : 0.0;
}

// L (Eq. 4.2) when the model has enough examples, else E (Eq. 4.1); `accepted` against the matching threshold.
// An empty model (no examples) accepts nothing.
[[nodiscard]] inline double descriptor_distance(const DescriptorSettings& s, std::span<const float> model,
                                                std::span<const float> d, bool& accepted) noexcept {
  const std::size_t dim = d.size();
  const int n = descriptor_examples(model);
  accepted = false;
  if (n < 1) return INFINITY;
  const bool mahalanobis = n >= s.mahalanobis_min_examples && n > 1;
  double sum = 0.0;
  for (std::size_t k = 0; k < dim; ++k) {
    const double e = static_cast<double>(d[k]) - static_cast<double>(model[1 + k]);
    if (mahalanobis) {
      const double var = static_cast<double>(model[1 + dim + k]) / static_cast<double>(n - 1);
      sum += e * e / (var > s.variance_floor ? var : s.variance_floor);
    } else {
      sum += e * e;
    }
  }
  accepted = sum <= (mahalanobis ? s.mahalanobis_max : s.euclidean_max);
  return sum;
}

}  // namespace cairn::particle
