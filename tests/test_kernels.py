"""The kernels against independent quadrature (scipy.integrate) and published constants."""
import math

import numpy as np
import pytest
from scipy import integrate, special

from sph_slepc.kernels import KERNEL_NAMES, make_kernel, sphere_area

H = 1.3  # any smoothing length: every check is scale-free
ALL = [(name, d) for name in KERNEL_NAMES for d in (1, 2, 3)]
POLYNOMIAL = [(name, d) for name, d in ALL if name != "gaussian"]
#: Breakpoints of the pieces, in units of h.
BREAKS = {"cubic-spline": [1.0], "quintic-spline": [1.0, 2.0]}

# w(0) h^d of the normalised kernels: Wendland (Dehnen & Aly 2012, Table 1, with their support
# H = 2h), Monaghan & Lattanzio cubic spline, Morris quintic spline, Gaussian.
W0 = {
    ("wendland-c2", 1): 5 / 8, ("wendland-c4", 1): 3 / 4, ("wendland-c6", 1): 55 / 64,
    ("wendland-c2", 2): 7 / (4 * math.pi), ("wendland-c4", 2): 9 / (4 * math.pi),
    ("wendland-c6", 2): 39 / (14 * math.pi),
    ("wendland-c2", 3): 21 / (16 * math.pi), ("wendland-c4", 3): 495 / (256 * math.pi),
    ("wendland-c6", 3): 1365 / (512 * math.pi),
    ("cubic-spline", 1): 2 / 3, ("cubic-spline", 2): 10 / (7 * math.pi), ("cubic-spline", 3): 1 / math.pi,
    # the quintic's f(0) = 3^5 - 6 2^5 + 15 = 66
    ("quintic-spline", 1): 66 / 120, ("quintic-spline", 2): 66 * 7 / (478 * math.pi),
    ("quintic-spline", 3): 66 / (120 * math.pi),
}


def radial_quad(kernel, f, radius=None):
    """∫_{R^d} f(|x|) dx by adaptive quadrature in r, split at the kernel's breakpoints."""
    R = kernel.support_radius if radius is None else radius
    points = [b * kernel.h for b in BREAKS.get(kernel.name, []) if b * kernel.h < R]
    value, _ = integrate.quad(lambda r: sphere_area(kernel.dim) * r ** (kernel.dim - 1) * f(r),
                              0.0, R, points=points or None, epsabs=1e-14, epsrel=1e-13, limit=200)
    return value


@pytest.mark.parametrize("name,dim", POLYNOMIAL)
def test_polynomial_kernels_are_normalised(name, dim):
    k = make_kernel(name, dim, H)
    assert radial_quad(k, lambda r: float(k.w(r))) == pytest.approx(1.0, abs=1e-13)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_gaussian_normalisation_and_truncation_loss(dim):
    """The matrix' Gaussian is cut at 3h: its mass is the χ-distribution CDF at 3√2 σ."""
    k = make_kernel("gaussian", dim, H)
    truncated = {1: special.erf(3.0), 2: 1.0 - math.exp(-9.0),
                 3: special.erf(3.0) - 6.0 / math.sqrt(math.pi) * math.exp(-9.0)}[dim]
    assert radial_quad(k, lambda r: float(k.w(r))) == pytest.approx(truncated, rel=1e-13)
    assert k.integral(truncated=True) == pytest.approx(truncated, rel=1e-13)
    assert k.integral(truncated=False) == pytest.approx(1.0, rel=1e-14)
    assert k.support_radius == pytest.approx(3.0 * H)


@pytest.mark.parametrize("name", KERNEL_NAMES)
def test_two_dimensional_normalisation_by_cartesian_quadrature(name):
    """∫∫ w(√(x²+y²)) dx dy over the quarter disc of the support, times 4."""
    k = make_kernel(name, 2, H)
    R = k.support_radius
    value, _ = integrate.dblquad(lambda x, y: float(k.w(math.hypot(x, y))), 0.0, R,
                                 0.0, lambda y: math.sqrt(max(R * R - y * y, 0.0)),
                                 epsabs=1e-13, epsrel=1e-12)
    expected = 1.0 - math.exp(-9.0) if name == "gaussian" else 1.0
    assert 4.0 * value == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("name,dim", POLYNOMIAL)
def test_published_normalisation_constants(name, dim):
    k = make_kernel(name, dim, H)
    assert float(k.w(0.0)) * H**dim == pytest.approx(W0[name, dim], rel=1e-13)


def test_wendland_c2_2d_constants():
    """Eq. (42): w(0) = 7/(4πh²), σ = sqrt(5/18) h, F∞ = 35/18."""
    k = make_kernel("wendland-c2", 2, H)
    assert k.normalisation == pytest.approx(7.0 / (4.0 * math.pi * H**2), rel=1e-14)
    assert k.sigma == pytest.approx(math.sqrt(5.0 / 18.0) * H, rel=1e-14)
    assert k.F_inf == pytest.approx(35.0 / 18.0, rel=1e-14)


def test_wendland_c2_2d_matrix_weight_eq43():
    """Eq. (43): W = -2 δr² w'/r = 35 δr² / (2π h⁴) (1 - q/2)³ (the spec's "h² W" has one h²
    too many: W itself is 35/(2πh²) (δr/h)² (1 - q/2)³)."""
    dr = 0.7
    k = make_kernel("wendland-c2", 2, 2.0, spacing=dr)
    q = np.linspace(0.0, 2.2, 45)
    W = -2.0 * dr**2 * k.dw_over_r(q * k.h)
    expected = 35.0 * dr**2 / (2.0 * math.pi * k.h**4) * np.clip(1.0 - q / 2.0, 0.0, None) ** 3
    np.testing.assert_allclose(W, expected, rtol=1e-13, atol=1e-16)


@pytest.mark.parametrize("name,dim", ALL)
def test_sigma_and_F_inf_by_quadrature(name, dim):
    """Eqs. (26) and (33) by independent quadrature (exact values for the untruncated Gaussian)."""
    k = make_kernel(name, dim, H)
    if name == "gaussian":
        assert k.sigma2 == pytest.approx(H**2 / 2.0, rel=1e-15)
        assert k.F_inf == 2.0
        return
    sigma2 = radial_quad(k, lambda r: r * r * float(k.w(r))) / dim
    assert k.sigma2 == pytest.approx(sigma2, rel=1e-13)
    F_inf = -2.0 * sigma2 * radial_quad(k, lambda r: float(k.dw_over_r(r)))
    assert k.F_inf == pytest.approx(F_inf, rel=1e-13)
    assert 1.7 < k.F_inf < 2.0  # "close to 2 for other kernels"


@pytest.mark.parametrize("name,dim", ALL)
def test_derivatives_against_finite_differences(name, dim):
    """w' by central differences; w'/r = w'/r for r > 0 and its limit w''(0) at r = 0."""
    k = make_kernel(name, dim, H)
    R = k.support_radius
    r = np.linspace(0.013, 0.987, 60) * R
    r = r[np.all(np.abs(r[:, None] / H - np.array(BREAKS.get(name, [9.0]))[None, :]) > 1e-3, axis=1)]
    eps = 1e-5 * H
    fd = (k.w(r + eps) - k.w(r - eps)) / (2.0 * eps)
    scale = np.max(np.abs(k.dw(r)))
    np.testing.assert_allclose(k.dw(r), fd, rtol=0, atol=1e-8 * scale)
    np.testing.assert_allclose(k.dw_over_r(r) * r, k.dw(r), rtol=1e-12, atol=1e-15 * scale)
    def second(e):  # 2 (w(e) - w(0)) / e² = w''(0) + O(e) (some kernels have a |r|³ term)
        return 2.0 * float(k.w(e) - k.w(0.0)) / e**2

    e = 1e-3 * H
    assert float(k.dw_over_r(0.0)) == pytest.approx(2.0 * second(e / 2) - second(e), rel=1e-5)
    assert float(k.dw_over_r(1e-9 * H)) == pytest.approx(float(k.dw_over_r(0.0)), rel=1e-7)
    assert np.isfinite(k.dw_over_r(0.0)) and k.dw_over_r(0.0) < 0.0


@pytest.mark.parametrize("name,dim", ALL)
def test_monotone_and_compact(name, dim):
    """w >= 0 (to rounding), w' <= 0, and nothing at or beyond the support radius."""
    k = make_kernel(name, dim, H)
    R = k.support_radius
    r = np.linspace(0.0, 1.2 * R, 2001)
    w0 = float(k.w(0.0))
    assert np.all(k.w(r) >= -1e-14 * w0)
    assert np.all(k.dw(r) <= 1e-14 * w0 / H)
    far = r >= R
    assert np.all(k.w(r[far]) == 0.0) and np.all(k.dw_over_r(r[far]) == 0.0)
    assert float(k.w(0.999 * R)) > 0.0


@pytest.mark.parametrize("name", ["cubic-spline", "quintic-spline"])
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_splines_continuous_at_breakpoints(name, dim):
    k = make_kernel(name, dim, H)
    for b in BREAKS[name]:
        lo, hi = b * H * (1 - 1e-12), b * H * (1 + 1e-12)
        for f in (k.w, k.dw, k.dw_over_r):
            assert float(f(lo)) == pytest.approx(float(f(hi)), rel=1e-9, abs=1e-12 * abs(float(f(0.5 * H))))


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_quintic_spline_relative_accuracy_near_the_support_edge(dim):
    k = make_kernel("quintic-spline", dim, H)
    q = np.array([2.9, 2.99, 2.999])
    np.testing.assert_allclose(k.w(q * H), k.normalisation * (3.0 - q) ** 5, rtol=1e-10)


def test_bad_kernels_are_refused():
    with pytest.raises(ValueError, match="unknown kernel"):
        make_kernel("wendland", 2, 1.0)
    with pytest.raises(ValueError, match="dimension"):
        make_kernel("gaussian", 4, 1.0)
    with pytest.raises(ValueError, match="positive"):
        make_kernel("gaussian", 2, 0.0)


@pytest.mark.parametrize("name,dim", ALL)
def test_the_laplacian_moment_within_a_radius_by_quadrature(name, dim):
    """m(ρ) = -(1/d) ∫_{|x|<ρ} r w' dx by independent quadrature; m(R) = ∫ w (= 1 but for the
    Gaussian's truncation), and ρ(kept) inverts it."""
    k = make_kernel(name, dim, H)
    R = k.support_radius
    for fraction in (0.3, 0.6, 1.0):
        rho = fraction * R
        expected = -radial_quad(k, lambda r: r * float(k.dw(r)), radius=rho) / dim
        assert k.laplacian_moment_within(rho) == pytest.approx(expected, rel=1e-12, abs=1e-15)
    whole = k.laplacian_moment_within(R)
    if name != "gaussian":
        assert whole == pytest.approx(1.0, rel=1e-13)
    else:  # by parts: ∫_{|x|<R} w dx - R w(R) S_d R^(d-1) / d
        assert whole == pytest.approx(k.integral() - R**dim * sphere_area(dim) * float(k.w(R - 1e-12)) / dim,
                                      rel=1e-10)
    for kept in (0.5, 0.7, 0.9):
        rho = k.radius_keeping_moment(kept)
        assert 0.0 < rho < R
        assert k.laplacian_moment_within(rho) == pytest.approx(kept * whole, rel=1e-12)
    with pytest.raises(ValueError, match="kept fraction"):
        k.radius_keeping_moment(1.0)
