"""The compiled trial engine: sensing, control law, motor band and RK4 fused in one Function.

One control sample k is

    m_k = sense(x_k),  seen = m_{k−d} (m_0 while k < d),  tau_k = law(x̂_k, r_k),
    x_{k+1} = RK4(x_k, band(tau_k))

where x̂_k is `seen` rolled forward through the controller's model (pm) under the last p
commands it sent, oldest first (controller.predict_steps = p; only those sent so far while
k < p; x̂_k = seen for p = 0): fjr_controller.predictor, with the same step expressions.

with the same expressions as the reference loop (fjr_controller.trial.simulate: the Plant,
fjr_sim.sensing.Sensor and the law Function), so both give the same numbers bit for bit.
CasADi's mapaccum runs CHUNK samples per call of compiled code (fjr_sim.compiled); the caller
runs chunks until the trial ends or runs away, then cuts the samples after the stop exactly
where the loop would have stopped (every sample depends only on earlier ones).

Inputs of the chunk Function: acc (state and the delay line of d measurements), R (5n × CHUNK
reference jets), W (4n × CHUNK scaled noise, if the sensing is noisy), pp (true plant), pm
(model), gains, motor, h [s] and res [rad] (if the encoder quantizes). Outputs: X (column k is
x_{k+1}), SEEN (what the law saw), TAU (commanded) and the accumulator after the chunk.
"""

import functools

import casadi as ca
import numpy as np

from fjr_controller.laws import law
from fjr_sim.arm import param_count, symbolic_arm
from fjr_sim.compiled import BufferedCall, compiled
from fjr_sim.plant_step import step_expressions

CHUNK = 1000  # samples per compiled call
BASE = 10  # mapaccum's unrolling base (a tower of loops of 10; larger code compiles slowly)


def measure(x, w, res, noisy, quantize):
    """The measurement of state x (4n) with scaled noise w: fjr_sim.sensing's formula."""
    if not noisy:
        return x
    m = x + w
    if quantize:
        half = x.shape[0] // 2
        angles = res * ca.floor(m[:half] / res + 0.5)
        return ca.vertcat(angles, m[half:])
    return m


@functools.lru_cache(maxsize=32)
def law_function(chain, gravity, method):
    """The compiled law: (m (4n), r (5n), pm, gains) -> tau (n)."""
    return compiled(law_definition(chain, gravity, method))


@functools.lru_cache(maxsize=32)
def law_definition(chain, gravity, method):
    """The law Function before compilation (it runs in CasADi's virtual machine)."""
    arm = symbolic_arm(chain, gravity)
    n, spec = arm.n, law(method)
    m, r = ca.SX.sym('m', 4 * n), ca.SX.sym('r', 5 * n)
    pm, gains = ca.SX.sym('pm', param_count(n)), ca.SX.sym('gains', spec.relative_degree)
    tau = spec.torque(arm, m, r, pm, gains)
    return ca.Function(f'fjr_law_{method}_n{n}', [m, r, pm, gains], [tau],
                       ['m', 'r', 'pm', 'gains'], ['tau'], {'cse': True})


@functools.lru_cache(maxsize=32)
def design_state_function(chain, gravity, method):
    """(r0 (5n), pm) -> x0 (4n): the law's design initial state at the path's start."""
    arm = symbolic_arm(chain, gravity)
    n = arm.n
    r0, pm = ca.SX.sym('r0', 5 * n), ca.SX.sym('pm', param_count(n))
    th, dth = law(method).design_state(arm, r0, pm)
    x0 = ca.vertcat(r0[:n], th, r0[n:2 * n], dth)
    return ca.Function(f'fjr_design_{method}_n{n}', [r0, pm], [x0])


@functools.lru_cache(maxsize=32)
def chunk_function(chain, gravity, method, substeps, delay, noisy, quantize, predict=0):
    """The compiled Function of CHUNK fused samples (see the module docstring)."""
    return compiled(chunk_definition(chain, gravity, method, substeps, delay, noisy, quantize,
                                     predict))


@functools.lru_cache(maxsize=32)
def chunk_definition(chain, gravity, method, substeps, delay, noisy, quantize, predict=0):
    """The chunk Function before compilation (it runs in CasADi's virtual machine).

    Kept: fjr_dlcc.fingerprint hashes its C text before the study compiles it, and building
    the definition is what costs (bench/fingerprint_cost.py).
    """
    arm = symbolic_arm(chain, gravity)
    n, spec = arm.n, law(method)
    width = 4 * n
    x = ca.SX.sym('x', width)
    line = ca.SX.sym('line', width * delay)  # m_{k−d} … m_{k−1}
    r, w = ca.SX.sym('r', 5 * n), ca.SX.sym('w', width if noisy else 0)
    pp, pm = ca.SX.sym('pp', param_count(n)), ca.SX.sym('pm', param_count(n))
    gains, motor = ca.SX.sym('gains', spec.relative_degree), ca.SX.sym('motor', 2 * n)
    h, res = ca.SX.sym('h'), ca.SX.sym('res', 1 if quantize else 0)
    m = measure(x, w, res, noisy, quantize)
    if delay:
        seen, line_next = line[:width], ca.vertcat(line[width:], m)
    else:
        seen, line_next = m, line
    ring, count = ca.SX.sym('ring', n * predict), ca.SX.sym('count', 1 if predict else 0)
    x_hat = seen
    for j in range(predict):  # the commands sent, oldest first; those not sent yet skipped
        stepped, _ = step_expressions(arm, x_hat, ring[j * n:(j + 1) * n], pm, motor, h,
                                      substeps)
        x_hat = ca.if_else(count[0] >= predict - j, stepped, x_hat)
    tau_cmd = spec.torque(arm, x_hat, r, pm, gains)
    x_next, _ = step_expressions(arm, x, tau_cmd, pp, motor, h, substeps)
    if predict:
        ring_next = ca.vertcat(ring[n:], tau_cmd)
        count_next = ca.fmin(count + 1, predict)
    else:
        ring_next, count_next = ring, count
    inputs = [r, w, pp, pm, gains, motor, h, res]
    body = ca.Function('body', [ca.vertcat(x, line, ring, count), *inputs],
                       [ca.vertcat(x_next, line_next, ring_next, count_next), seen, tau_cmd],
                       {'cse': True})
    accumulate = body.mapaccum('accumulate', CHUNK, 1, {'base': BASE})
    symbols = [ca.MX.sym(name, s.shape[0], CHUNK if name in ('R', 'W') else 1)
               for name, s in zip(('R', 'W', 'pp', 'pm', 'gains', 'motor', 'h', 'res'), inputs)]
    acc0 = ca.MX.sym('acc', width * (1 + delay) + n * predict + (1 if predict else 0))
    repeated = [s if s.shape[1] == CHUNK or s.shape[0] == 0 else ca.repmat(s, 1, CHUNK)
                for s in symbols]
    A, SEEN, TAU = accumulate(acc0, *repeated)
    name = (f'fjr_trial_{method}_n{n}_s{substeps}_d{delay}_{int(noisy)}{int(quantize)}'
            + (f'_p{predict}' if predict else ''))
    return ca.Function(name, [acc0, *symbols], [A[:width, :], SEEN, TAU, A[:, -1]],
                       ['acc', 'R', 'W', 'pp', 'pm', 'gains', 'motor', 'h', 'res'],
                       ['X', 'SEEN', 'TAU', 'acc_end'])


def sensing_structure(sensing):
    """(delay, noisy, quantize): the chunk Function's sensing arguments for `sensing`."""
    noisy = not sensing.exact and (sensing.position_noise > 0.0 or sensing.velocity_noise > 0.0
                                   or sensing.encoder_resolution > 0.0)
    return sensing.delay_steps, noisy, noisy and sensing.encoder_resolution > 0.0


@functools.lru_cache(maxsize=32)
def _buffered(f):
    return BufferedCall(f)


def run_chunks(chain, gravity, method, substeps, sensing, x0, m0, R, W, pp, pm, gains, motor, h,
               stops, predict=0):
    """States (k × 4n, x_0 first), commands and measurements of up to R's columns of samples.

    `stops(states, commands)` tells whether a chunk's rows (the states after each sample and
    the commands) contain where the trial stops; the engine then ends after that chunk and
    returns all rows computed (the caller cuts). m0 is the measurement of sample 0; `predict`
    the periods the law predicts ahead (controller.predict_steps).
    """
    d, noisy, quantize = sensing_structure(sensing)
    call = _buffered(chunk_function(chain, gravity, method, substeps, d, noisy, quantize,
                                    predict))
    samples = R.shape[1]
    n = len(x0) // 4
    acc = np.concatenate([x0, *([m0] * d), np.zeros(n * predict + (1 if predict else 0))])
    states, seen, taus = [np.asarray(x0, dtype=float)[None, :]], [], []
    res = np.array([sensing.encoder_resolution]) if quantize else np.zeros(0)
    for start in range(0, samples, CHUNK):
        cols = slice(start, start + CHUNK)
        Rc = _padded(R[:, cols])
        Wc = _padded(W[:, cols]) if noisy else np.zeros((0, CHUNK))
        X, S, T, acc_end = call(acc, Rc, Wc, pp, pm, gains, motor, h, res)
        states.append(X.T.copy())
        seen.append(S.T.copy())
        taus.append(T.T.copy())
        acc = acc_end.copy()
        if stops(states[-1], taus[-1]):
            break
    count = min(samples, sum(len(t) for t in taus))
    return (np.concatenate(states)[:count], np.concatenate(taus)[:count],
            np.concatenate(seen)[:count])


def _padded(block):
    """A (rows × CHUNK) block: the last column repeated past the data (computed, then cut)."""
    if block.shape[1] == CHUNK:
        return block
    pad = np.repeat(block[:, -1:], CHUNK - block.shape[1], axis=1)
    return np.concatenate([block, pad], axis=1)
