"""Re-derive the fuzzy controller's fitted defaults from the thesis's two stated forces.

Run: ``.venv/bin/python docs/fit_fuzzy_defaults.py`` (from the repository root).

The thesis (Section III.C) states F(-0.1 m/s) = -4.04 N, with only NSE and NME firing, and
F(+0.1 m/s) = +8.01 N for eq. (20).  With the sets as drawn in Fig. 15, those two forces fix
the NMF/PMF peak and the PSF widening; :func:`qcar_web.report.fit_fuzzy_defaults` solves for
them by root-finding (SciPy ``brentq``) and this script prints them beside the package
defaults (``qcar_web.Fuzzy``), which are the fit rounded to three decimals.
"""
from qcar_web.report import FUZZY_FIT_DECIMALS, fit_fuzzy_defaults, format_fuzzy_fit


def main() -> int:
    """Print the fit; exit status 1 if the defaults are not the fit to their decimals."""
    fit = fit_fuzzy_defaults()
    print(format_fuzzy_fit(fit))
    tol = 0.5 * 10.0 ** -FUZZY_FIT_DECIMALS
    ok = fit["max_abs_difference"] <= tol
    print(f"defaults reproduced to {tol:g} (half a unit in the {FUZZY_FIT_DECIMALS}rd decimal): "
          f"{'yes' if ok else 'NO'}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
