"""``gcs analyze``: frequency responses of every controller, predicted and identified.

``predict`` linearises each controller's closed loop about hover from the code that flies and
prints its margins and bandwidths (``gcs_tools/frequency/predict.py``); ``identify`` estimates the
same responses from chirp flights (``gcs_tools/frequency/identify.py``) and compares them with
the prediction. ``cli.py`` only parses the arguments; ``docs/frequency.md`` shows the results.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy import signal as sps

from dobc_sitl_shared.observers import OBSERVERS

from .frequency import identify as ident
from .frequency import predict as pred
from .frequency.plots import plot_transfer

__all__ = ["parse_observers", "parse_controllers", "parse_axes", "parse_freqs", "run_predict",
           "run_predict_position", "run_predict_imu", "through_estimator", "run_identify",
           "agreement_table"]


def parse_observers(text: str) -> list[str]:
    """``all`` or a comma-separated list of registry names."""
    if text == "all":
        return list(OBSERVERS)
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in OBSERVERS]
    if unknown or not names:
        raise ValueError(f"unknown observer(s) {', '.join(unknown) or text!r}; "
                         f"choose from {', '.join(OBSERVERS)} or all")
    return names


def parse_controllers(text: str) -> list[str]:
    """``--controllers``: ``all`` (those ``gcs analyze predict`` linearises) or a comma-separated
    list; a controller it cannot linearise is refused with the reason."""
    from .frequency.linearise import LINEARISED, NOT_LINEARISED
    if text.strip() == "all":
        return list(LINEARISED)
    chosen = [t.strip() for t in text.split(",") if t.strip()]
    for name in chosen or [""]:
        if name not in LINEARISED:
            why = NOT_LINEARISED.get(name)
            raise ValueError(f"controller {name} {why}" if why else
                             f"unknown controller {name!r}; one of {', '.join(LINEARISED)} "
                             "or all")
    return chosen


def parse_axes(text: str) -> list[str]:
    """``roll``, ``pitch``, ``yaw``, a comma-separated list of them, or ``all``."""
    if text == "all":
        return list(pred.AXIS_NAMES)
    axes = [a.strip() for a in text.split(",") if a.strip()]
    if not axes or any(a not in pred.AXIS_NAMES for a in axes):
        raise ValueError(f"axis must be roll, pitch, yaw, a list of them or all, got {text!r}")
    return axes


def parse_freqs(text: str | None):
    """``F1,F2,...`` in Hz (within 0 to 500), or None for the default grid."""
    if text is None:
        return None
    try:
        freqs = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"--freqs takes numbers in Hz separated by commas, got {text!r}") from None
    if not freqs:
        raise ValueError("--freqs needs at least one frequency")
    return np.array(freqs)


def _shape(result: dict, axes: list[str]) -> dict:
    """One axis: ``{observer: {...}}``; several: ``{observer: {axis: {...}}}``."""
    if len(axes) == 1:
        return {obs: data[axes[0]] for obs, data in result.items()}
    return result


def run_predict(observers, axes, freqs=None, out_dir=None,
                controllers=("backstepping",), step_s=None) -> tuple[dict, str]:
    """Predict; write the figures and the tables under ``out_dir`` if given.

    ``controllers``: each with each observer (``predict.predict``), rows and lines labelled
    ``predict.label``'s way. ``step_s``: the step responses too (``predict.step_responses``),
    and their table.

    Returns
    -------
    (dict, str)
        The JSON-ready result (shaped as the CLI prints it) and the two Markdown tables.
    """
    if step_s is not None and not 0.0 < step_s <= 600.0:
        raise ValueError(f"--steps takes a length in seconds, more than 0 and at most 600, "
                         f"got {step_s:g}")
    result = pred.predict(observers, axes, freqs, controllers, step_s)
    tables = pred.margins_table(result) + "\n\n" + pred.responses_table(result)
    if step_s is not None:
        tables += "\n\n" + pred.steps_table(result)
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        curves = result if freqs is None else pred.predict(observers, axes,
                                                           controllers=controllers)
        for axis in axes:
            for transfer in pred.TRANSFERS:
                plot_transfer(transfer, axis, {o: curves[o][axis][transfer] for o in curves},
                              None, out / "predicted")
        (out / "margins.md").write_text(tables + "\n")
    return pred.json_ready(_shape(result, axes)), tables


def run_predict_imu(observers, estimator: str = "ekf", out_dir=None,
                    logs=()) -> tuple[dict, str]:
    """The imu rung's rotor high-frequency RMS at hover per observer, predicted from the sensors'
    noise (``gcs_tools/frequency/imu_noise.py``), beside what the hover flights ``logs`` (one per
    observer, flown with ``estimator``) measured; the table also to ``out_dir/imu_rotor_hf.md``
    if given. Returns the JSON-ready ``{observer: {total, inputs, unsettled[, flown,
    flown_window_s]}}`` and the table."""
    from .frequency import imu_noise
    flown = imu_noise.flown_from_logs(logs)
    result = {obs: dict(imu_noise.predict_rotor_hf(obs, estimator)) for obs in observers}
    for obs, (rms, window) in flown.items():
        if obs in result:
            result[obs].update(flown=rms, flown_window_s=list(window))
    table = imu_noise.rotor_hf_table(result, {o: f for o, (f, _) in flown.items()} or None)
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "imu_rotor_hf.md").write_text(table + "\n")
    return pred.json_ready(result), table


def run_predict_position(observers, out_dir=None) -> tuple[dict, str]:
    """The position loop's margins with and without the force observer, per attitude observer
    and horizontal axis (``gcs_tools/frequency/position.py``); the table also to
    ``out_dir/position_margins.md`` if given."""
    from .frequency import position
    result = position.position_margins(observers)
    table = position.position_table(result)
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "position_margins.md").write_text(table + "\n")
    return pred.json_ready(result), table


def through_estimator(rec: ident.FlightRecord, axis: str, window_s=None) -> dict:
    """The prediction seen through the same estimator: the predicted closed loop driven by the
    logged input, identified as the flight was. What differs from the exact prediction here is
    the estimator's own error (segments, window, the sweep's ends), not the vehicle's."""
    system = pred.closed_loop(rec.observer)
    i = ident.AXIS_INDEX[axis]
    disturbed = np.nanmax(np.abs(rec.d[:, i])) > 0.0
    x = np.nan_to_num(rec.d[:, i] if disturbed else rec.r[:, i])

    def simulate(transfer, like):
        siso = pred.transfer_system(system, transfer, axis)
        _, y, _ = sps.dlsim((siso.a, siso.b, siso.c, siso.d, siso.dt), x)
        # Missing where the flight's samples are: the same record, window and padding.
        return np.where(np.isnan(like), np.nan, y[:, 0])

    angle, dhat, u = rec.angle.copy(), rec.dhat.copy(), rec.u.copy()
    if disturbed:
        angle[:, i] = simulate("d_to_angle", rec.angle[:, i])
        u = np.outer(simulate("d_to_rotor", rec.u @ ident.ROTOR1_PART[axis]),
                     4.0 * ident.ROTOR1_PART[axis])
        if rec.observer != "none":
            dhat[:, i] = simulate("d_to_dhat", rec.dhat[:, i])
    else:
        angle[:, i] = simulate("r_to_angle", rec.angle[:, i])
    synthetic = ident.FlightRecord(rec.t_s, rec.d, angle, dhat, rec.r, u, rec.observer, rec.dt,
                                   rec.attitude_mode)
    return ident.identify_record(synthetic, axis, window_s)


def _references(observer: str, axis: str) -> dict:
    system = pred.closed_loop(observer)
    return {t: pred.transfer_system(system, t, axis).siso
            for t in ("d_to_angle", "d_to_dhat", "d_to_rotor", "r_to_angle")
            if not (t == "d_to_dhat" and observer == "none")}


def run_identify(paths, axis: str, out_dir=None, window_s=None) -> tuple[dict, str]:
    """Identify each log, compare with the prediction, and draw the figures under ``out_dir``.

    Returns
    -------
    (dict, str)
        ``{observer: {transfer: {freq_hz, mag_db, phase_deg, coherence, reference_mag_db,
        reference_phase_deg, agreement, estimator_agreement, log, window_s}}}`` (JSON-ready;
        ``reference_*`` is the prediction averaged over each band as the estimate is) and a
        Markdown table of the agreements.
    """
    result: dict = {}
    for path in paths:
        rec = ident.load_record(str(path))
        got = ident.identify_record(rec, axis, window_s, _references(rec.observer, axis))
        seen = through_estimator(rec, axis, window_s)["transfers"]
        for transfer, curve in got["transfers"].items():
            entry = dict(curve)
            # The prediction averaged over each band as the estimate is (identify.py).
            entry["agreement"] = ident.agreement(curve, ident.reference_of(curve))
            # Against the prediction seen through the estimator: the vehicle's share.
            through = seen.get(transfer)
            if through is not None and through["freq_hz"] == curve["freq_hz"]:
                h_seen = 10.0 ** (np.asarray(through["mag_db"]) / 20.0) * np.exp(
                    1j * np.radians(through["phase_deg"]))
                entry["estimator_agreement"] = ident.agreement(curve, h_seen)
            entry["log"] = str(path)
            entry["window_s"] = got["window_s"]
            result.setdefault(rec.observer, {})[transfer] = entry
    if out_dir is not None:
        _identify_figures(result, axis, Path(out_dir))
    return pred.json_ready(result), agreement_table(result)


def _identify_figures(result: dict, axis: str, out: Path) -> None:
    observers = [o for o in OBSERVERS if o in result]
    curves = pred.predict(observers, [axis])
    transfers = [t for t in pred.TRANSFERS if any(t in result[o] for o in observers)]
    for transfer in transfers:
        identified = {o: result[o].get(transfer) for o in observers if transfer in result[o]}
        predicted = {o: curves[o][axis][transfer] for o in identified}
        plot_transfer(transfer, axis, predicted, identified, out)


def _num(value, digits):
    return "–" if value is None or (isinstance(value, float) and math.isnan(value)) \
        else f"{value:.{digits}f}"


def agreement_table(result: dict) -> str:
    """Markdown: per observer and transfer, the band compared and the largest differences."""
    rows = ["| observer | transfer | band, coherence > 0.9 [Hz] | bins | max |Δ| [dB] | "
            "max |Δ| [deg] | within 1 dB / 5° | "
            "vs the prediction through the same estimator: max |Δ| [dB / deg] |",
            "|---|---|---|---|---|---|---|---|"]
    for obs in [o for o in OBSERVERS if o in result]:
        for transfer in [t for t in pred.TRANSFERS if t in result[obs]]:
            a = result[obs][transfer]["agreement"]
            e = result[obs][transfer].get("estimator_agreement") or {}
            band = ("–" if not a["band_hz"] else
                    f"{a['band_hz'][0]:.2f} to {a['band_hz'][1]:.1f}")
            rows.append(f"| {obs} | {transfer} | {band} | {a['bins']} | "
                        f"{_num(a['max_mag_err_db'], 2)} | {_num(a['max_phase_err_deg'], 1)} | "
                        f"{'yes' if a['within'] else 'no'} | "
                        f"{_num(e.get('max_mag_err_db'), 2)} / "
                        f"{_num(e.get('max_phase_err_deg'), 1)} |")
    return "\n".join(rows)
