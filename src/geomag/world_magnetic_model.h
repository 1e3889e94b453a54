// compassd — the World Magnetic Model (WMM): the Earth's main field at a
// place and date, from a degree-12 spherical-harmonic model (NOAA/NCEI and
// the British Geological Survey; WMM2025 is shipped in config/wmm/).
//
// Math only: no I/O, no allocation, no exceptions. The equations are those
// of the WMM technical report (Chulliat et al., "The US/UK World Magnetic
// Model for 2025-2030", NOAA NCEI), numbered here as there:
//
//   1. Geodetic → geocentric (WGS 84: A = 6378.137 km, 1/f = 298.257223563,
//      e² = f(2 − f)). For geodetic latitude φ and height h above the
//      ellipsoid, with the prime-vertical radius R_c = A / √(1 − e² sin²φ):
//        p = (R_c + h) cos φ,   z = (R_c (1 − e²) + h) sin φ,
//        r = √(p² + z²),        φ' = asin(z / r)          (geocentric).
//   2. Secular variation: every Gauss coefficient moves linearly from the
//      model's epoch t₀:  g(t) = g + (t − t₀) ġ,  h(t) = h + (t − t₀) ḣ
//      (t in decimal years, see DecimalYear()).
//   3. Field in geocentric spherical components (reference radius
//      a = 6371.2 km, λ longitude, μ = sin φ'), with P̆ₙᵐ the Schmidt
//      semi-normalised associated Legendre functions of μ:
//        X' =  Σₙ (a/r)ⁿ⁺² Σₘ (g cos mλ + h sin mλ) dP̆ₙᵐ/dθ    (north)
//        Y' =  Σₙ (a/r)ⁿ⁺² Σₘ m (g sin mλ − h cos mλ) P̆ₙᵐ / cos φ'  (east)
//        Z' = −Σₙ (n+1)(a/r)ⁿ⁺² Σₘ (g cos mλ + h sin mλ) P̆ₙᵐ     (down)
//      where θ = 90° − φ' is the geocentric colatitude (dP/dφ' = −dP/dθ).
//      P̆ and dP̆/dθ come from the stable recursions in θ
//        P̆₀⁰ = 1, P̆₁¹ = sin θ, P̆ₙⁿ = √((2n−1)/(2n)) sin θ P̆ₙ₋₁ⁿ⁻¹ (n ≥ 2),
//        P̆ₙᵐ = [(2n−1) cos θ P̆ₙ₋₁ᵐ − √((n−1)² − m²) P̆ₙ₋₂ᵐ] / √(n² − m²),
//      and their θ-derivatives term by term.
//   4. Rotation back to the ellipsoid (ψ = φ' − φ):
//        X = X' cos ψ − Z' sin ψ,  Y = Y',  Z = X' sin ψ + Z' cos ψ.
//   5. H = √(X² + Y²), F = √(H² + Z²), D = atan2(Y, X), I = atan2(Z, H).
//
// The 1/cos φ' of Y' is singular at the geographic poles, where declination
// is undefined anyway (every direction is south); the latitude is clamped to
// ±(90° − 1e-7°) there, which changes no field component by more than
// 1e-5 nT and gives the limit of D along the meridian λ.
//
// Accuracy against NOAA's published WMM2025 test values (declination and
// inclination printed to 0.01°, intensities to 0.1 nT): see
// test/geomag/world_magnetic_model_test.cc.
#ifndef COMPASSD_GEOMAG_WORLD_MAGNETIC_MODEL_H_
#define COMPASSD_GEOMAG_WORLD_MAGNETIC_MODEL_H_

#include <array>

namespace compassd {

// The model's degree (WMM: 12).
inline constexpr int kWmmDegree = 12;

// Below this horizontal intensity, nT, a magnetic compass is unreliable:
// NOAA's "blackout zone" of the WMM (H < 2000 nT; 2000–6000 nT is its
// "caution zone"). Regions: around the magnetic poles.
inline constexpr double kWmmBlackoutHorizontalNt = 2000.0;

// A model's coefficients (the contents of a WMM.COF file). Index [n][m],
// 1 ≤ n ≤ 12, 0 ≤ m ≤ n; the rest is 0.
struct WmmCoefficients {
  double epoch_year = 0.0;      // t₀, decimal year (2025.0 for WMM2025)
  std::array<char, 32> name{};  // "WMM-2025" (NUL-terminated)
  std::array<char, 16> release_date{};  // as printed in the file, "11/13/2024"
  std::array<std::array<double, kWmmDegree + 1>, kWmmDegree + 1> g{};     // nT
  std::array<std::array<double, kWmmDegree + 1>, kWmmDegree + 1> h{};     // nT
  std::array<std::array<double, kWmmDegree + 1>, kWmmDegree + 1> g_dot{}; // nT/year
  std::array<std::array<double, kWmmDegree + 1>, kWmmDegree + 1> h_dot{}; // nT/year

  // A model is valid for five years from its epoch (NOAA's rule for the
  // WMM: 2025.0 ≤ t < 2030.0 for WMM2025).
  double valid_until_year() const { return epoch_year + 5.0; }
};

// The field at one place and time, in the local geodetic frame (north,
// east, down), as NOAA publishes it.
struct WmmField {
  double north_nT = 0.0;       // X
  double east_nT = 0.0;        // Y
  double down_nT = 0.0;        // Z
  double horizontal_nT = 0.0;  // H
  double total_nT = 0.0;       // F
  double declination_deg = 0.0;  // D, east of true north positive, (−180, 180]
  double inclination_deg = 0.0;  // I, below the horizontal positive, [−90, 90]

  // NOAA's blackout zone: the horizontal field is too weak for a compass.
  bool blackout() const { return horizontal_nT < kWmmBlackoutHorizontalNt; }
};

// The field of `model` at geodetic latitude/longitude (degrees, WGS 84;
// longitude east positive, any value), height above the ellipsoid (km) and
// decimal year. Pure; no allocation. Inputs are not range-checked here
// (the config loader does): a non-finite input gives non-finite output.
WmmField EvaluateWmm(const WmmCoefficients& model, double latitude_deg, double longitude_deg,
                     double height_km, double decimal_year);

// NOAA's decimal year of a calendar date (proleptic Gregorian):
// year + (day of year − 1) / (days in that year), e.g. 2025-07-02 →
// 2025.4986. Returns a negative value for an impossible date (month 13,
// February 30, ...).
double DecimalYear(int year, int month, int day);

}  // namespace compassd

#endif  // COMPASSD_GEOMAG_WORLD_MAGNETIC_MODEL_H_
