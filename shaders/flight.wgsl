// The closed-loop flight kernel: one invocation flies one (particle, scenario)
// pair for up to `steps` steps. CPU twin: src/kernel/ (keep in sync: every
// expression below is written in the same order as there, because the
// software adapter must reproduce the CPU bit for bit): flight.rs for the
// closed loop, fmath.rs for the shader-style math, params.rs and
// anfis_layout.rs for the layouts.
//
// Rules (docs/design.md §7): no loops inside a step (llvmpipe stops an invocation after
// ~65,535 loop iterations in total, so the only loop is the step loop and the
// host dispatches a few thousand steps at a time); no built-in exp/sin/cos/tan;
// no fma; canonical forms Mesa's optimiser leaves alone; constants written
// with the `f` suffix so they parse straight to f32 like Rust's.

// The structs (FlightParams, ParticleController, FlightState, Dispatch), the
// status and mode codes, layout offsets, workgroup size, gains stride, fmath
// and noise constants and the channel family/sign tables are declared in
// Rust and emitted as shaders/generated.wgsl, which this file is compiled
// after (src/backend/wgsl_prelude.rs).

@group(0) @binding(0) var<storage, read> params: array<FlightParams>;
@group(0) @binding(1) var<storage, read> gains: array<f32>;
@group(0) @binding(2) var<storage, read_write> states: array<FlightState>;
@group(0) @binding(3) var<uniform> dispatch: Dispatch;
// What the swarm reads back: cost bits, status, step, diverged_at per flight
// (keep in sync with `FlightResult` in src/backend/mod.rs).
@group(0) @binding(4) var<storage, read_write> results: array<vec4<u32>>;
// One controller per particle, read when PER_PARTICLE is on (else a
// one-element placeholder).
@group(0) @binding(5) var<storage, read> controllers: array<ParticleController>;
// One pruning threshold per slot of this chunk (index: local), read when PRUNE is on (else a one-element
// placeholder): the flight stops, PRUNED, once its running weighted ITAE
// reaches it (the twin of `prune_check` in src/kernel/flight.rs).
@group(0) @binding(6) var<storage, read> thresholds: array<f32>;
// The slots of this chunk still flying, in slot order (index: local): the
// host compacts them between dispatches, so an invocation whose flight
// stopped (pruned, diverged, done) is given back instead of idling in its
// SIMD group. A flight's bits do not depend on the invocation that flies it.
@group(0) @binding(7) var<storage, read> live: array<u32>;

// Realism terms compiled in (pipeline-overridable; the host sets them from
// the batch's scenarios, so the paper's plant runs without their code). The
// CPU twin tests the same per-scenario flags.
override AIR: bool = true;
override NOISE: bool = true;
override LAG: bool = true;
// Each particle flies its own controller (`controllers`), not the scenario's.
override PER_PARTICLE: bool = false;
// o() hides partial results from the optimiser (the exact kernel's default).
override OPAQUE: bool = true;
// The batch carries pruning thresholds (`thresholds`).
override PRUNE: bool = false;
// Some scenario flies the airframe path (FlightParams::airframe).
override AIRFRAME: bool = false;
// Some scenario flies the Crazyflie cascade (FlightParams.cascade; it is
// always on the airframe path).
override CRAZYFLIE: bool = false;
// Some scenario flies PX4's cascade (always on the airframe path).
override PX4: bool = false;


// ---- fmath (kernel/fmath.rs) ---------------------------------------------

// Opaque identity. Mesa reassociates inexact add and multiply chains (it
// turned p*e + q*de + r into p*e + (q*de + r) on llvmpipe 22.3), which the
// CPU does not; it cannot look through a select on a runtime uniform, so
// every partial result of a chain of three or more terms passes through o().
// `dispatch.steps` is never 0. CPU twin: fmath::o, the identity.
// With OPAQUE off (the `declared` kernel, exact by NoContraction alone, and
// the `fast` one) o() is the plain identity (docs/design.md §13).
fn o(x: f32) -> f32 {
    if (OPAQUE) {
        return select(x, 0.0f, dispatch.steps == 0u);
    }
    return x;
}


fn non_finite(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) == 0x7f800000u;
}

fn is_nan(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7fffffffu) > 0x7f800000u;
}

// A NaN input is taken as 0: min/max of NaN is the implementation's (docs/design.md §13).
fn qexp(x_in: f32) -> f32 {
    let x = select(min(max(x_in, -87.0f), 88.0f), 0.0f, is_nan(x_in));
    let n = floor(x * LOG2E + 0.5f);
    let r = (x - n * LN2_HI) - n * LN2_LO;
    let p = 1.0f
        + r * (1.0f
            + r * (0.5f
                + r * (0.16666667f
                    + r * (0.041666668f
                        + r * (0.008333334f + r * (0.001388889f + r * 0.0001984127f))))));
    let scale = bitcast<f32>(u32(i32(n) + 127) << 23u);
    return p * scale;
}

fn sincos(x: f32) -> vec2<f32> {
    let k = floor(x * TWO_OVER_PI + 0.5f);
    let r = (x - k * PIO2_HI) - k * PIO2_LO;
    let r2 = r * r;
    let s = r
        + r * r2
            * (-0.16666667f
                + r2 * (0.008333334f + r2 * (-0.0001984127f + r2 * 0.000002755732f)));
    let c = 1.0f
        + r2 * (-0.5f
            + r2 * (0.041666668f
                + r2 * (-0.001388889f + r2 * (0.000024801587f + r2 * -0.0000002755732f))));
    // k mod 4 in float, then an integer in [0, 3]: never a float→int
    // conversion of a huge or NaN k (docs/design.md §13; twin of fmath::sincos).
    let m = k - o(4.0f * floor(k * 0.25f));
    let q = i32(select(m, 0.0f, is_nan(m)));
    let sn = select(select(select(-c, -s, q == 2), c, q == 1), s, q == 0);
    let cs = select(select(select(s, -c, q == 2), -s, q == 1), c, q == 0);
    return vec2<f32>(sn, cs);
}

// asin for |x| <= 1, the input clamped (a NaN taken as 0): Cephes' asinf
// polynomial (twin of fmath::asin).
fn fasin(x_in: f32) -> f32 {
    let x = select(min(max(x_in, -1.0f), 1.0f), 0.0f, is_nan(x_in));
    let a = abs(x);
    let big = 0.5f < a;
    let zb = o(1.0f - a) * 0.5f;
    let z = select(a * a, zb, big);
    let s = select(a, fsqrt(zb), big);
    let p = z
        * (0.16666752f
            + z * (0.074953005f
                + z * (0.045470025f + z * (0.024181312f + z * 0.0421632f))));
    var r = s + s * p;
    r = select(r, FRAC_PI_2 - o(r + r), big);
    return select(r, -r, x < 0.0f);
}

// acos on fasin, the input clamped (twin of fmath::acos).
fn facos(x_in: f32) -> f32 {
    let x = select(min(max(x_in, -1.0f), 1.0f), 0.0f, is_nan(x_in));
    let up = fasin(fsqrt(o(1.0f - x) * 0.5f));
    let down = fasin(fsqrt(o(1.0f + x) * 0.5f));
    let mid = FRAC_PI_2 - fasin(x);
    let r = select(mid, o(up + up), 0.5f < x);
    return select(r, PI - o(down + down), x < -0.5f);
}

// ---- noise (kernel/noise.rs) ---------------------------------------------

fn hash32(x_in: u32) -> u32 {
    var x = x_in;
    x = x ^ (x >> 16u);
    x = x * 0x7feb352du;
    x = x ^ (x >> 15u);
    x = x * 0x846ca68bu;
    x = x ^ (x >> 16u);
    return x;
}

fn noise_hash(seed: u32, step: u32, channel: u32, i: u32) -> u32 {
    let h0 = hash32(seed ^ 0x9e3779b9u);
    let h1 = hash32(h0 ^ step);
    return hash32(h1 ^ (channel * 4u + i));
}


// The four 24-bit uniforms are summed exactly as integers and converted
// once: in float, Mesa factors the shared 2⁻²⁴ out of the sum (even through
// o()), which rounds differently from the CPU.
fn irwin_hall(seed: u32, step: u32, channel: u32) -> f32 {
    let sum = (noise_hash(seed, step, channel, 0u) >> 8u)
        + (noise_hash(seed, step, channel, 1u) >> 8u)
        + (noise_hash(seed, step, channel, 2u) >> 8u)
        + (noise_hash(seed, step, channel, 3u) >> 8u);
    return o(o(o(f32(sum) * TWO_M24) - 2.0f) * SQRT3);
}

// What a sensor reads of v on a channel: v + σ·n (twin of kernel::noise::noisy).
fn noisy(v: f32, sigma: f32, seed: u32, step: u32, channel: u32) -> f32 {
    return o(v + o(sigma * irwin_hall(seed, step, channel)));
}

// ---- state and reference (kernel/state.rs, kernel/reference.rs) --------

struct S12 {
    v: array<f32, 12>,
}

fn reference(fp: ptr<function, FlightParams>, i: u32, t: f32) -> f32 {
    let axis = (*fp).reference[i];
    let stepped = select(0.0f, 1.0f, t >= axis[2]);
    let ramp = max(t - axis[4], 0.0f);
    let sc = sincos(axis[6] * t + axis[7]);
    return o(o(axis[0] + axis[1] * stepped) + axis[3] * ramp) + axis[5] * sc.x;
}

// Twin of kernel::flight::init_state.
fn init_state(fp: ptr<function, FlightParams>) -> FlightState {
    var st: FlightState;
    // Below the position level the position is flown absolutely.
    let absolute = (*fp).level != LEVEL_POSITION;
    st.rel_state[0] = (*fp).initial[0] - select(reference(fp, 0u, 0.0f), 0.0f, absolute);
    st.rel_state[1] = (*fp).initial[1] - select(reference(fp, 1u, 0.0f), 0.0f, absolute);
    st.rel_state[2] = (*fp).initial[2] - select(reference(fp, 2u, 0.0f), 0.0f, absolute);
    st.rel_state[5] = (*fp).initial[3];
    // φ, θ, vx, vy, vz, p, q, r.
    st.rel_state[3] = (*fp).initial_motion[0];
    st.rel_state[4] = (*fp).initial_motion[1];
    st.rel_state[6] = (*fp).initial_motion[2];
    st.rel_state[7] = (*fp).initial_motion[3];
    st.rel_state[8] = (*fp).initial_motion[4];
    st.rel_state[9] = (*fp).initial_motion[5];
    st.rel_state[10] = (*fp).initial_motion[6];
    st.rel_state[11] = (*fp).initial_motion[7];
    if (LAG && (*fp).inv_motor_tau != 0.0f) {
        st.rotor = vec4<f32>((*fp).omega_hover);
    }
    if (AIRFRAME && (*fp).airframe != 0u) {
        st.rotor = vec4<f32>((*fp).rotor_hover[0], (*fp).rotor_hover[1], (*fp).rotor_hover[2], (*fp).rotor_hover[3]);
    }
    st.pref[0] = st.rel_state[0];
    st.pref[1] = st.rel_state[1];
    st.pref[2] = st.rel_state[2];
    st.pref[3] = (*fp).initial[3] - reference(fp, 3u, 0.0f);
    if ((*fp).penalties != 0u) {
        for (var i = 0u; i < 4u; i++) {
            st.firmware[FW_OVERSHOOT + i] = -FW_PEAK_START;
        }
    }
    return st;
}

fn reference_increment(fp: ptr<function, FlightParams>, i: u32, k: u32) -> f32 {
    let axis = (*fp).reference[i];
    let t0 = o(f32(k) * (*fp).dt);
    let t1 = o(f32(k + 1u) * (*fp).dt);
    let jump = axis[1] * (select(0.0f, 1.0f, t1 >= axis[2]) - select(0.0f, 1.0f, t0 >= axis[2]));
    let ramp = select(select(0.0f, axis[3] * (t1 - axis[4]), t1 > axis[4]), axis[3] * (*fp).dt, t0 >= axis[4]);
    let t_mid = o((f32(k) + 0.5f) * (*fp).dt);
    let sc = sincos(axis[6] * t_mid + axis[7]);
    return o(jump + ramp) + axis[8] * sc.y;
}

// ---- plant and RK4 (kernel/plant.rs) -----------------------------------

// Twin of kernel::plant::Air: the wind and c_d/m, and the impulse's torque,
// held over a step.
struct Air {
    on: bool,
    wind: vec3<f32>,
    cd_over_m: f32,
    kick: bool,
    torque: vec3<f32>,
}

// Twin of kernel::flight::wind.
fn wind(fp: ptr<function, FlightParams>, i: u32, t: f32) -> f32 {
    let timing = (*fp).wind[WIND_GUST_TIMING];
    let inside = t >= timing[0] && t <= o(timing[0] + timing[1]);
    let cos_g = sincos(timing[2] * o(t - timing[0])).y;
    let gust = select(0.0f, o(0.5f * (*fp).wind[WIND_GUST][i]) * o(1.0f - cos_g), inside);
    let s0 = (*fp).wind[WIND_SINES + 3u * i];
    let s1 = (*fp).wind[WIND_SINES + 3u * i + 1u];
    let s2 = (*fp).wind[WIND_SINES + 3u * i + 2u];
    let sine0 = s0[0] * sincos(o(s0[1] * t) + s0[2]).x;
    let sine1 = s1[0] * sincos(o(s1[1] * t) + s1[2]).x;
    let sine2 = s2[0] * sincos(o(s2[1] * t) + s2[2]).x;
    return o(o(o(o((*fp).wind[WIND_MEAN][i] + gust) + sine0) + sine1) + sine2);
}

fn deriv(fp: ptr<function, FlightParams>, state: array<f32, 12>, u: vec4<f32>, inv_m: f32, inv_j: vec3<f32>, air: Air) -> array<f32, 12> {
    let p = state[9];
    let q = state[10];
    let r = state[11];
    let phi = sincos(state[3]);
    let th = sincos(state[4]);
    let psi = sincos(state[5]);
    let sphi = phi.x;
    let cphi = phi.y;
    let sth = th.x;
    let cth = th.y;
    let spsi = psi.x;
    let cpsi = psi.y;
    let t_over_m = o(u.x * inv_m);
    let cphi_sth = o(cphi * sth);
    let qr = o(q * r);
    let pr = o(p * r);
    let pq = o(p * q);
    let q_sphi_r_cphi = q * sphi + r * cphi;
    // Every derivative leaves through o(): the RK4 stages share factors (T/m,
    // 1/J, U), and Mesa would otherwise factor k2 + k3 = (A2 + A3)·T/m.
    var d = array<f32, 12>(
        state[6],
        state[7],
        state[8],
        o(p + q_sphi_r_cphi * o(sth / cth)),
        o(q * cphi - r * sphi),
        o(q_sphi_r_cphi / cth),
        o(o(cphi_sth * cpsi + sphi * spsi) * t_over_m),
        o(o(cphi_sth * spsi - sphi * cpsi) * t_over_m),
        o(o(o(cphi * cth) * t_over_m) - (*fp).g),
        o(u.y * inv_j.x + (*fp).ax * qr),
        o(u.z * inv_j.y + (*fp).ay * pr),
        o(u.w * inv_j.z + (*fp).az * pq),
    );
    if (air.on) {
        let cd = air.cd_over_m;
        d[6] = o(d[6] + o(cd * o(air.wind.x - state[6])));
        d[7] = o(d[7] + o(cd * o(air.wind.y - state[7])));
        d[8] = o(d[8] + o(cd * o(air.wind.z - state[8])));
    }
    if (air.kick) {
        d[9] = o(d[9] + o(air.torque.x * inv_j.x));
        d[10] = o(d[10] + o(air.torque.y * inv_j.y));
        d[11] = o(d[11] + o(air.torque.z * inv_j.z));
    }
    return d;
}

fn axpy(state: array<f32, 12>, h: f32, k: array<f32, 12>) -> array<f32, 12> {
    return array<f32, 12>(
        state[0] + h * k[0],
        state[1] + h * k[1],
        state[2] + h * k[2],
        state[3] + h * k[3],
        state[4] + h * k[4],
        state[5] + h * k[5],
        state[6] + h * k[6],
        state[7] + h * k[7],
        state[8] + h * k[8],
        state[9] + h * k[9],
        state[10] + h * k[10],
        state[11] + h * k[11],
    );
}

fn comb(x: f32, h6: f32, a: f32, b: f32, c: f32, d: f32) -> f32 {
    return x + h6 * o(o(a + 2.0f * o(b + c)) + d);
}

fn rk4(fp: ptr<function, FlightParams>, state: array<f32, 12>, u: vec4<f32>, inv_m: f32, inv_j: vec3<f32>, air: Air) -> array<f32, 12> {
    let k1 = deriv(fp, state, u, inv_m, inv_j, air);
    let k2 = deriv(fp, axpy(state, (*fp).half_dt, k1), u, inv_m, inv_j, air);
    let k3 = deriv(fp, axpy(state, (*fp).half_dt, k2), u, inv_m, inv_j, air);
    let k4 = deriv(fp, axpy(state, (*fp).dt, k3), u, inv_m, inv_j, air);
    let h6 = (*fp).sixth_dt;
    return array<f32, 12>(
        comb(state[0], h6, k1[0], k2[0], k3[0], k4[0]),
        comb(state[1], h6, k1[1], k2[1], k3[1], k4[1]),
        comb(state[2], h6, k1[2], k2[2], k3[2], k4[2]),
        comb(state[3], h6, k1[3], k2[3], k3[3], k4[3]),
        comb(state[4], h6, k1[4], k2[4], k3[4], k4[4]),
        comb(state[5], h6, k1[5], k2[5], k3[5], k4[5]),
        comb(state[6], h6, k1[6], k2[6], k3[6], k4[6]),
        comb(state[7], h6, k1[7], k2[7], k3[7], k4[7]),
        comb(state[8], h6, k1[8], k2[8], k3[8], k4[8]),
        comb(state[9], h6, k1[9], k2[9], k3[9], k4[9]),
        comb(state[10], h6, k1[10], k2[10], k3[10], k4[10]),
        comb(state[11], h6, k1[11], k2[11], k3[11], k4[11]),
    );
}

// Twin of kernel::flight::forces: the true Ma·Ωs.
fn forces(fp: ptr<function, FlightParams>, w: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(
        (*fp).k * o(o(o(w.x + w.y) + w.z) + w.w),
        (*fp).kl * (w.w - w.y),
        (*fp).kl * (w.z - w.x),
        (*fp).d * o(o(o(w.y - w.x) + w.w) - w.z),
    );
}

fn square4(w: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(o(w.x * w.x), o(w.y * w.y), o(w.z * w.z), o(w.w * w.w));
}

// The 16 states of RK4 with motor lag (twin of kernel::flight::rk4_lag).
struct S16 {
    s: array<f32, 12>,
    w: vec4<f32>,
}

fn deriv_lag(fp: ptr<function, FlightParams>, state: array<f32, 12>, rotor: vec4<f32>, omega_cmd: vec4<f32>, inv_m: f32, inv_j: vec3<f32>, air: Air) -> S16 {
    let u = forces(fp, square4(rotor));
    let d = deriv(fp, state, u, inv_m, inv_j, air);
    let tau = (*fp).inv_motor_tau;
    let dw = vec4<f32>(
        o(o(omega_cmd.x - rotor.x) * tau),
        o(o(omega_cmd.y - rotor.y) * tau),
        o(o(omega_cmd.z - rotor.z) * tau),
        o(o(omega_cmd.w - rotor.w) * tau),
    );
    return S16(d, dw);
}

fn w_at(rotor: vec4<f32>, h: f32, k: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(rotor.x + h * k.x, rotor.y + h * k.y, rotor.z + h * k.z, rotor.w + h * k.w);
}

fn rk4_lag(fp: ptr<function, FlightParams>, state: array<f32, 12>, rotor: vec4<f32>, omega_cmd: vec4<f32>, inv_m: f32, inv_j: vec3<f32>, air: Air) -> S16 {
    let half = (*fp).half_dt;
    let full = (*fp).dt;
    let a1 = deriv_lag(fp, state, rotor, omega_cmd, inv_m, inv_j, air);
    let a2 = deriv_lag(fp, axpy(state, half, a1.s), w_at(rotor, half, a1.w), omega_cmd, inv_m, inv_j, air);
    let a3 = deriv_lag(fp, axpy(state, half, a2.s), w_at(rotor, half, a2.w), omega_cmd, inv_m, inv_j, air);
    let a4 = deriv_lag(fp, axpy(state, full, a3.s), w_at(rotor, full, a3.w), omega_cmd, inv_m, inv_j, air);
    let h6 = (*fp).sixth_dt;
    var out: S16;
    out.s = array<f32, 12>(
        comb(state[0], h6, a1.s[0], a2.s[0], a3.s[0], a4.s[0]),
        comb(state[1], h6, a1.s[1], a2.s[1], a3.s[1], a4.s[1]),
        comb(state[2], h6, a1.s[2], a2.s[2], a3.s[2], a4.s[2]),
        comb(state[3], h6, a1.s[3], a2.s[3], a3.s[3], a4.s[3]),
        comb(state[4], h6, a1.s[4], a2.s[4], a3.s[4], a4.s[4]),
        comb(state[5], h6, a1.s[5], a2.s[5], a3.s[5], a4.s[5]),
        comb(state[6], h6, a1.s[6], a2.s[6], a3.s[6], a4.s[6]),
        comb(state[7], h6, a1.s[7], a2.s[7], a3.s[7], a4.s[7]),
        comb(state[8], h6, a1.s[8], a2.s[8], a3.s[8], a4.s[8]),
        comb(state[9], h6, a1.s[9], a2.s[9], a3.s[9], a4.s[9]),
        comb(state[10], h6, a1.s[10], a2.s[10], a3.s[10], a4.s[10]),
        comb(state[11], h6, a1.s[11], a2.s[11], a3.s[11], a4.s[11]),
    );
    out.w = vec4<f32>(
        comb(rotor.x, h6, a1.w.x, a2.w.x, a3.w.x, a4.w.x),
        comb(rotor.y, h6, a1.w.y, a2.w.y, a3.w.y, a4.w.y),
        comb(rotor.z, h6, a1.w.z, a2.w.z, a3.w.z, a4.w.z),
        comb(rotor.w, h6, a1.w.w, a2.w.w, a3.w.w, a4.w.w),
    );
    return out;
}

// ---- mixer (kernel/mixer.rs) ------------------------------------------

// Twin of kernel::fmath::sqrt: 1/√x from the bit-trick seed and three
// Newton steps, then x·(1/√x) — no driver-precision `sqrt`.
fn fsqrt(x: f32) -> f32 {
    let xs = max(x, 1e-30f);
    var y = bitcast<f32>(0x5f3759dfu - (bitcast<u32>(xs) >> 1u));
    let half_x = o(0.5f * xs);
    y = y * o(1.5f - o(half_x * o(y * y)));
    y = y * o(1.5f - o(half_x * o(y * y)));
    y = y * o(1.5f - o(half_x * o(y * y)));
    return o(x * y);
}

// Twin of kernel::flight::omega_sq_command: the nominal Ma⁻¹, ωᵢ² clamped.
fn omega_sq_command(fp: ptr<function, FlightParams>, thrust: f32, tau_phi: f32, tau_theta: f32, tau_psi: f32) -> vec4<f32> {
    // Each rotor's share of the demand, in ω² (rad²/s²).
    let lift = thrust * (*fp).inv_4k;
    let roll = tau_phi * (*fp).inv_2kl;
    let pitch = tau_theta * (*fp).inv_2kl;
    let yaw = tau_psi * (*fp).inv_4d;
    // ω₁² … ω₄², rotors 1–4 of eq. (13).
    let w1 = min(max(o(lift - pitch) - yaw, 0.0f), (*fp).omega_max_sq);
    let w2 = min(max(o(lift - roll) + yaw, 0.0f), (*fp).omega_max_sq);
    let w3 = min(max(o(lift + pitch) - yaw, 0.0f), (*fp).omega_max_sq);
    let w4 = min(max(o(lift + roll) + yaw, 0.0f), (*fp).omega_max_sq);
    return vec4<f32>(w1, w2, w3, w4);
}

// ---- airframe (kernel/airframe.rs) ------------------------------------

// m·v, each row's sum in order (twin of kernel::airframe::mat4_vec).
fn mat4_vec(m: array<array<f32, 4>, 4>, v: vec4<f32>) -> vec4<f32> {
    var out: vec4<f32>;
    for (var i = 0u; i < 4u; i++) {
        let r = m[i];
        out[i] = o(o(o(r[0] * v.x + r[1] * v.y) + r[2] * v.z) + r[3] * v.w);
    }
    return out;
}

// PX4's thrust model THR_MDL_FAC on a normalised thrust (twin of
// kernel::airframe::thrust_model).
fn thrust_model(fp: ptr<function, FlightParams>, t: f32) -> f32 {
    if ((*fp).curve_4f == 0.0f) {
        return t;
    }
    let root = fsqrt(o((*fp).curve_a2 + o((*fp).curve_4f * t)));
    return min(max(o(o(root - (*fp).curve_a) * (*fp).curve_inv_2f), 0.0f), 1.0f);
}

// The firmware's motor commands by command type (twin of
// kernel::airframe::motor_command).
fn motor_command(fp: ptr<function, FlightParams>, demand: vec4<f32>) -> vec4<f32> {
    let top = (*fp).command_max;
    let per_newton = (*fp).command_per_newton;
    var cmd: vec4<f32>;
    if ((*fp).motor_model == 1u) {
        for (var i = 0u; i < 4u; i++) {
            cmd[i] = floor(o(max(demand[i], 0.0f) * per_newton));
        }
        let high = max(max(max(cmd.x, cmd.y), cmd.z), cmd.w);
        let excess = max(high - top, 0.0f);
        for (var i = 0u; i < 4u; i++) {
            cmd[i] = max(cmd[i] - excess, 0.0f);
        }
        return cmd;
    }
    if ((*fp).motor_model == 2u) {
        for (var i = 0u; i < 4u; i++) {
            cmd[i] = thrust_model(fp, min(max(o(demand[i] * per_newton), 0.0f), 1.0f));
        }
        return cmd;
    }
    for (var i = 0u; i < 4u; i++) {
        cmd[i] = min(max(o(demand[i] * per_newton), 0.0f), top);
    }
    return cmd;
}

// The output each rotor settles at (twin of kernel::airframe::rotor_target).
fn rotor_target(fp: ptr<function, FlightParams>, cmd: vec4<f32>) -> vec4<f32> {
    if ((*fp).motor_model == 1u) {
        return cmd;
    }
    var r: vec4<f32>;
    for (var i = 0u; i < 4u; i++) {
        if ((*fp).motor_model == 2u) {
            r[i] = o((*fp).rotor_min + o((*fp).rotor_span * cmd[i]));
        } else {
            r[i] = fsqrt(cmd[i]);
        }
    }
    return r;
}

// One step of the up/down lag (twin of kernel::airframe::lag).
fn rotor_lag(fp: ptr<function, FlightParams>, rotor: vec4<f32>, goal: vec4<f32>) -> vec4<f32> {
    var r: vec4<f32>;
    for (var i = 0u; i < 4u; i++) {
        let share = select((*fp).lag_down, (*fp).lag_up, rotor[i] < goal[i]);
        r[i] = rotor[i] + share * o(goal[i] - rotor[i]);
    }
    return r;
}

// Thrust and torques of the true rotors at their outputs (twin of
// kernel::airframe::rotor_thrust and applied).
fn applied(fp: ptr<function, FlightParams>, rotor: vec4<f32>) -> vec4<f32> {
    let gain = (*fp).thrust_gain;
    var f: vec4<f32>;
    for (var i = 0u; i < 4u; i++) {
        if ((*fp).thrust_square != 0u) {
            f[i] = o(gain * o(rotor[i] * rotor[i]));
        } else {
            f[i] = o(gain * rotor[i]);
        }
    }
    return mat4_vec((*fp).effect, f);
}

// ---- anfis (kernel/anfis.rs) --------------------------------------------

fn memberships(x: f32, block: array<f32, ANFIS_FLOATS>, centres: u32, widths: u32) -> vec3<f32> {
    let d0 = x - block[centres];
    let d1 = x - block[centres + 1u];
    let d2 = x - block[centres + 2u];
    let l0 = -(o(d0 * d0) * block[widths]);
    let l1 = -(o(d1 * d1) * block[widths + 1u]);
    let l2 = -(o(d2 * d2) * block[widths + 2u]);
    let m = max(max(l0, l1), l2);
    return vec3<f32>(qexp(l0 - m), qexp(l1 - m), qexp(l2 - m));
}

// Rule r's consequent p·e + q·ė + r.
fn rule(block: array<f32, ANFIS_FLOATS>, r: u32, e: f32, de: f32) -> f32 {
    let at = ANFIS_CONSEQUENTS + 3u * r;
    return o(block[at] * e + block[at + 1u] * de) + block[at + 2u];
}

fn anfis(a: array<f32, ANFIS_FLOATS>, e: f32, de: f32) -> f32 {
    let mu = memberships(e, a, ANFIS_E_CENTRES, ANFIS_E_WIDTHS);
    let nu = memberships(de, a, ANFIS_DE_CENTRES, ANFIS_DE_WIDTHS);
    let row0 = o(o(nu.x * rule(a, 0u, e, de) + nu.y * rule(a, 1u, e, de)) + nu.z * rule(a, 2u, e, de));
    let row1 = o(o(nu.x * rule(a, 3u, e, de) + nu.y * rule(a, 4u, e, de)) + nu.z * rule(a, 5u, e, de));
    let row2 = o(o(nu.x * rule(a, 6u, e, de) + nu.y * rule(a, 7u, e, de)) + nu.z * rule(a, 8u, e, de));
    let num = o(o(mu.x * row0 + mu.y * row1) + mu.z * row2);
    let den = o(o(mu.x + mu.y) + mu.z) * o(o(nu.x + nu.y) + nu.z);
    return num / den;
}

// ---- cascade: paper (kernel/cascades/paper.rs) ---------------------------

// Twin of kernel::cascades::paper::CascadeOut: prefiltered references q (x,
// y, z, ψ, as their distance to the raw ones), errors e and rates de per
// channel, and the commands u = θ_d, φ_d, u_z, τφ, τθ, τψ.
struct CascadeOut {
    q: vec4<f32>,
    e: array<f32, 6>,
    de: array<f32, 6>,
    u: array<f32, 6>,
}

// One channel's command: PID, or the scaled ANFIS(+I) (twin of
// kernel::cascades::paper::control).
fn control(fp: ptr<function, FlightParams>, g0: u32, c: u32, e: f32, de: f32, integ: f32) -> f32 {
    let pid = (*fp).pid[c];
    let kp = pid[0];
    let ki = pid[1];
    let kd = pid[2];
    let mode = (*fp).mode[c];
    if (mode == MODE_PID) {
        return o(kp * e + ki * integ) + kd * de;
    }
    let fam = family(c);
    let ge = gains[g0 + 3u * fam];
    let gd = gains[g0 + 3u * fam + 1u];
    let gu = gains[g0 + 3u * fam + 2u];
    let out = anfis((*fp).anfis[fam], ge * e, gd * de);
    let sign = channel_sign(c);
    let u = sign * o(gu * out);
    return select(u, u + ki * integ, mode == MODE_ANFIS_I);
}

// What the cascade commands from what was sensed: the position loop new
// where it ticks (`pos`), held (`hold`) where not, then the attitude loop
// likewise (twin of kernel::cascades::paper::command_ticking; `command`
// passes true, true and `command_rated` the loops' ticks).
fn paper_command(fp: ptr<function, FlightParams>, g0: u32, st: ptr<function, FlightState>, sensed: array<f32, 7>, psi_ctrl: f32, pos: bool, att: bool) -> CascadeOut {
    let keep = (*fp).prefilter_keep;
    let qx = keep * (*st).pref[0];
    let qy = keep * (*st).pref[1];
    let qz = keep * (*st).pref[2];
    let qpsi = keep * (*st).pref[3];

    let n_filt = (*fp).n_filter;
    let ex = qx - sensed[0];
    let dex = n_filt * (ex - (*st).filt[0]);
    let ey = qy - sensed[1];
    let dey = n_filt * (ey - (*st).filt[1]);
    let ez = qz - sensed[2];
    let dez = -sensed[6];
    var theta_d = (*st).hold[0];
    var phi_d = (*st).hold[1];
    var uz = (*st).hold[2];
    if (pos) {
        theta_d = control(fp, g0, 0u, ex, dex, (*st).integ[0]);
        phi_d = control(fp, g0, 1u, ey, dey, (*st).integ[1]);
        uz = control(fp, g0, 2u, ez, dez, (*st).integ[2]);
    }
    let ephi = phi_d - sensed[3];
    let dephi = n_filt * (ephi - (*st).filt[3]);
    let eth = theta_d - sensed[4];
    let deth = n_filt * (eth - (*st).filt[4]);
    let epsi = qpsi - psi_ctrl;
    let depsi = n_filt * (epsi - (*st).filt[5]);
    var tau_phi = (*st).hold[3];
    var tau_theta = (*st).hold[4];
    var tau_psi = (*st).hold[5];
    if (att) {
        tau_phi = control(fp, g0, 3u, ephi, dephi, (*st).integ[3]);
        tau_theta = control(fp, g0, 4u, eth, deth, (*st).integ[4]);
        tau_psi = control(fp, g0, 5u, epsi, depsi, (*st).integ[5]);
    }
    return CascadeOut(
        vec4<f32>(qx, qy, qz, qpsi),
        array<f32, 6>(ex, ey, ez, ephi, eth, epsi),
        array<f32, 6>(dex, dey, dez, dephi, deth, depsi),
        array<f32, 6>(theta_d, phi_d, uz, tau_phi, tau_theta, tau_psi),
    );
}

// The cascade's own state after the step: the integrators and derivative
// filters of the loops that ticked, each by its own step (twin of
// kernel::cascades::paper::update_ticking).
fn paper_update(st: ptr<function, FlightState>, cmd: CascadeOut, pos: bool, dt_pos: f32, att: bool, dt_att: f32) {
    // f + dt * o(de), not f + dn * (e - f): Mesa turns that lerp shape into flrp.
    if (pos) {
        (*st).integ[0] = (*st).integ[0] + dt_pos * cmd.e[0];
        (*st).integ[1] = (*st).integ[1] + dt_pos * cmd.e[1];
        (*st).integ[2] = (*st).integ[2] + dt_pos * cmd.e[2];
        (*st).filt[0] = (*st).filt[0] + dt_pos * o(cmd.de[0]);
        (*st).filt[1] = (*st).filt[1] + dt_pos * o(cmd.de[1]);
    }
    if (att) {
        (*st).integ[3] = (*st).integ[3] + dt_att * cmd.e[3];
        (*st).integ[4] = (*st).integ[4] + dt_att * cmd.e[4];
        (*st).integ[5] = (*st).integ[5] + dt_att * cmd.e[5];
        (*st).filt[3] = (*st).filt[3] + dt_att * o(cmd.de[3]);
        (*st).filt[4] = (*st).filt[4] + dt_att * o(cmd.de[4]);
        (*st).filt[5] = (*st).filt[5] + dt_att * o(cmd.de[5]);
    }
}

// ---- cascade: crazyflie (kernel/cascades/crazyflie.rs) -------------------

// The firmware's state estimate and gyro: position, world velocity (m, m/s),
// roll, legacy pitch, yaw (deg), gyro x, y, z (deg/s).
struct CfMeasured {
    pos: vec3<f32>,
    vel: vec3<f32>,
    att: vec3<f32>,
    gyro: vec3<f32>,
}

// Twin of kernel::cascades::crazyflie::Tick.
struct CfTick {
    motors: vec4<f32>,
    s: array<f32, FIRMWARE_SLOTS>,
    bad: bool,
    saturated: bool,
}

// What the firmware measures of vx, vy, p, q or r (i 0-4): noise channels
// 7-11 (twin of crazyflie::motion).
fn cf_motion(fp: ptr<function, FlightParams>, i: u32, v: f32, k: u32) -> f32 {
    if ((*fp).noise == 0u) {
        return v;
    }
    return noisy(v, (*fp).noise_motion[i], (*fp).noise_seed, k, 7u + i);
}

// Wrapped once into [-180, 180] (twin of crazyflie::wrap).
fn cf_wrap(a: f32) -> f32 {
    let up = select(a, a + 360.0f, a < -180.0f);
    return select(up, a - 360.0f, 180.0f < a);
}

// lpf2pApply of PID i's D signal (twin of crazyflie::lpf2p).
fn cf_lpf2p(fp: ptr<function, FlightParams>, s: ptr<function, array<f32, FIRMWARE_SLOTS>>, i: u32, sample: f32) -> f32 {
    let b = (*fp).firmware_lpf[i];
    let d1 = (*s)[CF_LPF + 2u * i];
    let d2 = (*s)[CF_LPF + 2u * i + 1u];
    var d0 = o(sample - d1 * b[2]) - d2 * b[3];
    d0 = select(d0, sample, non_finite(d0));
    let out = o(o(d0 * b[0] + d1 * b[1]) + d2 * b[0]);
    (*s)[CF_LPF + 2u * i + 1u] = d1;
    (*s)[CF_LPF + 2u * i] = d0;
    return out;
}

// pidUpdate of PID i (twin of crazyflie::pid).
fn cf_pid(fp: ptr<function, FlightParams>, s: ptr<function, array<f32, FIRMWARE_SLOTS>>, bad: ptr<function, bool>, i: u32, desired: f32, measured: f32, dt: f32, inv_dt: f32, yaw: bool) -> f32 {
    let gain = (*fp).firmware[i];
    let lim = (*fp).firmware_limits[i];
    var error = desired - measured;
    var delta = (*s)[CF_PREV + i] - measured;
    if (yaw) {
        error = cf_wrap(error);
        delta = cf_wrap(delta);
    }
    let out_p = gain[0] * error;
    let raw = o(delta * inv_dt);
    var deriv = raw;
    if (lim[2] != 0.0f) {
        deriv = cf_lpf2p(fp, s, i, raw);
    }
    deriv = select(deriv, 0.0f, is_nan(deriv));
    let out_d = gain[2] * deriv;
    var integ = (*s)[CF_INTEG + i] + error * dt;
    *bad = *bad || non_finite(integ);
    if (lim[0] != 0.0f) {
        integ = min(max(integ, -lim[0]), lim[0]);
    }
    (*s)[CF_INTEG + i] = integ;
    let out_i = gain[1] * integ;
    let out_ff = gain[3] * desired;
    var output = o(o(out_p + out_d) + out_i) + out_ff;
    *bad = *bad || non_finite(output);
    (*s)[CF_PREV + i] = measured;
    if (lim[1] != 0.0f) {
        output = min(max(output, -lim[1]), lim[1]);
    }
    return output;
}

// controllerPidReinitialize (twin of crazyflie::reinitialize).
fn cf_reinitialize(s: array<f32, FIRMWARE_SLOTS>, m: CfMeasured) -> array<f32, FIRMWARE_SLOTS> {
    var out = s;
    for (var i = 0u; i < CF_ATT_D; i++) {
        out[i] = 0.0f;
    }
    out[CF_PREV + 0u] = m.pos.x;
    out[CF_PREV + 1u] = m.pos.y;
    out[CF_PREV + 2u] = m.pos.z;
    out[CF_PREV + 6u] = m.att.x;
    out[CF_PREV + 7u] = m.att.y;
    out[CF_PREV + 8u] = m.att.z;
    out[CF_ATT_D] = m.att.x;
    out[CF_ATT_D + 1u] = m.att.y;
    return out;
}

// The position and velocity PIDs (twin of crazyflie::position_loop).
fn cf_position_loop(fp: ptr<function, FlightParams>, s: ptr<function, array<f32, FIRMWARE_SLOTS>>, bad: ptr<function, bool>, m: CfMeasured, sp: vec3<f32>) {
    let dt = (*fp).dt_pos;
    let inv_dt = (*fp).firmware_misc[2];
    let sc = sincos(o(m.att.z * CF_RAD));
    let sin_yaw = sc.x;
    let cos_yaw = sc.y;
    let set_bx = sp.x * cos_yaw + sp.y * sin_yaw;
    let set_by = sp.y * cos_yaw - sp.x * sin_yaw;
    let bx = m.pos.x * cos_yaw + m.pos.y * sin_yaw;
    let by = m.pos.y * cos_yaw - m.pos.x * sin_yaw;
    let vx_set = cf_pid(fp, s, bad, 0u, set_bx, bx, dt, inv_dt, false);
    let vy_set = cf_pid(fp, s, bad, 1u, set_by, by, dt, inv_dt, false);
    let vz_set = cf_pid(fp, s, bad, 2u, sp.z, m.pos.z, dt, inv_dt, false);
    let bvx = m.vel.x * cos_yaw + m.vel.y * sin_yaw;
    let bvy = m.vel.y * cos_yaw - m.vel.x * sin_yaw;
    let pitch = -cf_pid(fp, s, bad, 3u, vx_set, bvx, dt, inv_dt, false);
    let roll = -cf_pid(fp, s, bad, 4u, vy_set, bvy, dt, inv_dt, false);
    let r_limit = (*fp).firmware_misc[0];
    let p_limit = (*fp).firmware_misc[1];
    (*s)[CF_ATT_D] = min(max(roll, -r_limit), r_limit);
    (*s)[CF_ATT_D + 1u] = min(max(pitch, -p_limit), p_limit);
    let raw = cf_pid(fp, s, bad, 5u, vz_set, m.vel.z, dt, inv_dt, false);
    let base = (*fp).firmware[12][0];
    let thrust_min = (*fp).firmware[12][1];
    var thrust = o(raw * 1000.0f) + base;
    thrust = select(thrust, thrust_min, thrust < thrust_min);
    (*s)[CF_THRUST] = min(max(thrust, 0.0f), 65535.0f);
}

// The attitude and rate PIDs (twin of crazyflie::attitude_loop).
fn cf_attitude_loop(fp: ptr<function, FlightParams>, s: ptr<function, array<f32, FIRMWARE_SLOTS>>, bad: ptr<function, bool>, m: CfMeasured) {
    let dt = (*fp).dt_att;
    let inv_dt = (*fp).firmware_misc[3];
    let roll_d = (*s)[CF_ATT_D];
    let pitch_d = (*s)[CF_ATT_D + 1u];
    let yaw_d = (*s)[CF_ATT_D + 2u];
    let roll_rate = cf_pid(fp, s, bad, 6u, roll_d, m.att.x, dt, inv_dt, false);
    let pitch_rate = cf_pid(fp, s, bad, 7u, pitch_d, m.att.y, dt, inv_dt, false);
    let yaw_rate = cf_pid(fp, s, bad, 8u, yaw_d, m.att.z, dt, inv_dt, true);
    let roll = cf_pid(fp, s, bad, 9u, roll_rate, m.gyro.x, dt, inv_dt, false);
    let pitch = cf_pid(fp, s, bad, 10u, pitch_rate, -m.gyro.y, dt, inv_dt, false);
    let yaw = cf_pid(fp, s, bad, 11u, yaw_rate, m.gyro.z, dt, inv_dt, false);
    (*s)[CF_CONTROL] = trunc(min(max(roll, -32767.0f), 32767.0f));
    (*s)[CF_CONTROL + 1u] = trunc(min(max(pitch, -32767.0f), 32767.0f));
    (*s)[CF_CONTROL + 2u] = -trunc(min(max(yaw, -32767.0f), 32767.0f));
}

// Legacy power distribution and the cap (twin of crazyflie::power_distribution);
// whether it saturated goes to the tick.
fn cf_power_distribution(thrust: f32, control: vec3<f32>, idle: f32, tick: ptr<function, CfTick>) -> vec4<f32> {
    let r = trunc(o(control.x * 0.5f));
    let p = trunc(o(control.y * 0.5f));
    let y = control.z;
    let m = vec4<f32>(
        trunc(o(o(thrust - r) + p) + y),
        trunc(o(o(thrust - r) - p) - y),
        trunc(o(o(thrust + r) - p) + y),
        trunc(o(o(thrust + r) + p) - y),
    );
    let high = max(max(max(max(0.0f, m.x), m.y), m.z), m.w);
    let reduction = max(high - 65535.0f, 0.0f);
    var out: vec4<f32>;
    var saturated = 0.0f < reduction;
    for (var i = 0u; i < 4u; i++) {
        let capped = m[i] - reduction;
        saturated = saturated || capped < idle;
        out[i] = select(capped, idle, capped < idle);
    }
    (*tick).saturated = saturated;
    return out;
}

// One stabilizer tick (twin of crazyflie::command): the record for the step
// and the tick's motors and state.
fn cf_command(fp: ptr<function, FlightParams>, st: ptr<function, FlightState>, state: array<f32, 12>, sensed: array<f32, 7>, r: vec4<f32>, k: u32, tick: ptr<function, CfTick>) -> CascadeOut {
    // Every unit conversion through o(): Mesa folds a product of constants
    // (x·DEG·RAD) into one.
    let m = CfMeasured(
        vec3<f32>(r.x + sensed[0], r.y + sensed[1], r.z + sensed[2]),
        vec3<f32>(cf_motion(fp, 0u, state[6], k), cf_motion(fp, 1u, state[7], k), sensed[6]),
        vec3<f32>(o(sensed[3] * CF_DEG), -o(sensed[4] * CF_DEG), o(sensed[5] * CF_DEG)),
        vec3<f32>(
            o(cf_motion(fp, 2u, state[9], k) * CF_DEG),
            o(cf_motion(fp, 3u, state[10], k) * CF_DEG),
            o(cf_motion(fp, 4u, state[11], k) * CF_DEG),
        ),
    );
    var s = (*st).firmware;
    if (k == 0u) {
        s = cf_reinitialize(s, m);
    }
    var bad = false;
    let pos = k % (*fp).every_pos == 0u;
    let att = k % (*fp).every_att == 0u;
    if (att) {
        s[CF_ATT_D + 2u] = cf_wrap(o(r.w * CF_DEG));
    }
    if (pos) {
        cf_position_loop(fp, &s, &bad, m, r.xyz);
    }
    if (att) {
        cf_attitude_loop(fp, &s, &bad, m);
    }
    if (s[CF_THRUST] <= 0.0f) {
        s = cf_reinitialize(s, m);
        s[CF_ATT_D + 2u] = m.att.z;
        s[CF_CONTROL] = 0.0f;
        s[CF_CONTROL + 1u] = 0.0f;
        s[CF_CONTROL + 2u] = 0.0f;
    }
    let control = vec3<f32>(s[CF_CONTROL], s[CF_CONTROL + 1u], s[CF_CONTROL + 2u]);
    (*tick).motors = cf_power_distribution(s[CF_THRUST], control, (*fp).firmware[12][2], tick);
    (*tick).s = s;
    (*tick).bad = bad;
    let phi_d = o(s[CF_ATT_D] * CF_RAD);
    let theta_d = -o(s[CF_ATT_D + 1u] * CF_RAD);
    return CascadeOut(
        vec4<f32>(0.0f, 0.0f, 0.0f, 0.0f),
        array<f32, 6>(-sensed[0], -sensed[1], -sensed[2], phi_d - sensed[3], theta_d - sensed[4], r.w - sensed[5]),
        array<f32, 6>(-state[6], -state[7], -sensed[6], -state[9], -state[10], -state[11]),
        array<f32, 6>(theta_d, phi_d, s[CF_THRUST], control.x, control.y, control.z),
    );
}

// ---- quat (kernel/quat.rs) -----------------------------------------------

// Quaternions w, x, y, z as PX4's matrix library computes them (twins of
// kernel::quat).
fn q_dot3(a: vec3<f32>, b: vec3<f32>) -> f32 {
    return o(a[0] * b[0] + a[1] * b[1]) + a[2] * b[2];
}

fn q_cross(a: vec3<f32>, b: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]);
}

fn q_normalized3(v: vec3<f32>) -> vec3<f32> {
    let n = fsqrt(q_dot3(v, v));
    return vec3<f32>(v[0] / n, v[1] / n, v[2] / n);
}

fn q_mul(a: vec4<f32>, b: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(
        o(o(a[0] * b[0] - a[1] * b[1]) - a[2] * b[2]) - a[3] * b[3],
        o(o(a[0] * b[1] + a[1] * b[0]) + a[2] * b[3]) - a[3] * b[2],
        o(o(a[0] * b[2] - a[1] * b[3]) + a[2] * b[0]) + a[3] * b[1],
        o(o(a[0] * b[3] + a[1] * b[2]) - a[2] * b[1]) + a[3] * b[0],
    );
}

fn q_mul_pure(a: vec4<f32>, v: vec3<f32>) -> vec4<f32> {
    return vec4<f32>(
        o(-(a[1] * v[0]) - a[2] * v[1]) - a[3] * v[2],
        o(a[0] * v[0] + a[2] * v[2]) - a[3] * v[1],
        o(a[0] * v[1] - a[1] * v[2]) + a[3] * v[0],
        o(a[0] * v[2] + a[1] * v[1]) - a[2] * v[0],
    );
}

fn q_pure_mul(v: vec3<f32>, b: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(
        o(-(v[0] * b[1]) - v[1] * b[2]) - v[2] * b[3],
        o(v[0] * b[0] + v[1] * b[3]) - v[2] * b[2],
        o(v[1] * b[0] - v[0] * b[3]) + v[2] * b[1],
        o(v[0] * b[2] - v[1] * b[1]) + v[2] * b[0],
    );
}

fn q_mul_yaw(a: vec4<f32>, w: f32, z: f32) -> vec4<f32> {
    return vec4<f32>(a[0] * w - a[3] * z, a[1] * w + a[2] * z, a[2] * w - a[1] * z, a[0] * z + a[3] * w);
}

fn q_norm_sq(q: vec4<f32>) -> f32 {
    return o(o(q[0] * q[0] + q[1] * q[1]) + q[2] * q[2]) + q[3] * q[3];
}

fn q_inversed(q: vec4<f32>) -> vec4<f32> {
    let n = q_norm_sq(q);
    return vec4<f32>(q[0] / n, -q[1] / n, -q[2] / n, -q[3] / n);
}

fn q_normalized(q: vec4<f32>) -> vec4<f32> {
    let n = fsqrt(q_norm_sq(q));
    return vec4<f32>(q[0] / n, q[1] / n, q[2] / n, q[3] / n);
}

fn q_canonical(q: vec4<f32>) -> vec4<f32> {
    var negative = false;
    for (var j = 0u; j < 4u; j++) {
        let i = 3u - j;
        let decides = FLT_EPSILON < abs(q[i]);
        negative = (negative && !decides) || (q[i] < 0.0f && decides);
    }
    return vec4<f32>(select(q[0], -q[0], negative), select(q[1], -q[1], negative),
        select(q[2], -q[2], negative), select(q[3], -q[3], negative));
}

fn q_dcm_z(q: vec4<f32>) -> vec3<f32> {
    let a = q[0];
    let b = q[1];
    let c = q[2];
    let d = q[3];
    return vec3<f32>(2.0f * o(a * c + b * d), 2.0f * o(c * d - a * b), o(o(a * a - b * b) - c * c) + d * d);
}

fn q_rotate(q: vec4<f32>, v: vec3<f32>) -> vec3<f32> {
    let r = q_mul(q_mul_pure(q, v), q_inversed(q));
    return vec3<f32>(r[1], r[2], r[3]);
}

fn q_rotate_inverse(q: vec4<f32>, v: vec3<f32>) -> vec3<f32> {
    let r = q_mul(q_inversed(q), q_pure_mul(v, q));
    return vec3<f32>(r[1], r[2], r[3]);
}

fn q_from_axis_angle(v: vec3<f32>) -> vec4<f32> {
    let angle = fsqrt(q_dot3(v, v));
    let sc = sincos(o(angle * 0.5f));
    let tiny = angle < 1e-10f;
    let safe = select(angle, 1.0f, tiny);
    let q = vec4<f32>(sc.y, (v[0] / safe) * sc.x, (v[1] / safe) * sc.x, (v[2] / safe) * sc.x);
    return vec4<f32>(select(q[0], 1.0f, tiny), select(q[1], 0.0f, tiny), select(q[2], 0.0f, tiny),
        select(q[3], 0.0f, tiny));
}

fn q_from_two_vectors(src: vec3<f32>, dst: vec3<f32>) -> vec4<f32> {
    let cr = q_cross(src, dst);
    let w = q_dot3(src, dst) + fsqrt(q_dot3(src, src) * q_dot3(dst, dst));
    return q_normalized(vec4<f32>(w, cr[0], cr[1], cr[2]));
}

// sqrt(t) and 0.5/sqrt(t) of one Shepperd branch.
fn q_branch(t_in: f32) -> vec2<f32> {
    let t = fsqrt(t_in);
    return vec2<f32>(o(0.5f * t), o(0.5f / t));
}

fn q_from_columns(x: vec3<f32>, y: vec3<f32>, z: vec3<f32>) -> vec4<f32> {
    let r00 = x[0];
    let r11 = y[1];
    let r22 = z[2];
    let r01 = y[0];
    let r02 = z[0];
    let r10 = x[1];
    let r12 = z[1];
    let r20 = x[2];
    let r21 = y[2];
    let trace = o(r00 + r11) + r22;
    let b0 = q_branch(1.0f + trace);
    let q0 = vec4<f32>(b0.x, (r21 - r12) * b0.y, (r02 - r20) * b0.y, (r10 - r01) * b0.y);
    let b1 = q_branch(o(o(1.0f + r00) - r11) - r22);
    let q1 = vec4<f32>((r21 - r12) * b1.y, b1.x, (r10 + r01) * b1.y, (r02 + r20) * b1.y);
    let b2 = q_branch(o(o(1.0f - r00) + r11) - r22);
    let q2 = vec4<f32>((r02 - r20) * b2.y, (r10 + r01) * b2.y, b2.x, (r21 + r12) * b2.y);
    let b3 = q_branch(o(o(1.0f - r00) - r11) + r22);
    let q3 = vec4<f32>((r10 - r01) * b3.y, (r02 + r20) * b3.y, (r21 + r12) * b3.y, b3.x);
    let first = 0.0f < trace;
    let second = r11 < r00 && r22 < r00;
    let third = r22 < r11;
    var out: vec4<f32>;
    for (var i = 0u; i < 4u; i++) {
        var rest = select(q3[i], q2[i], third);
        rest = select(rest, q1[i], second);
        out[i] = select(rest, q0[i], first);
    }
    return out;
}

fn q_from_euler(roll: f32, pitch: f32, yaw: f32) -> vec4<f32> {
    let r = sincos(o(roll * 0.5f));
    let p = sincos(o(pitch * 0.5f));
    let y = sincos(o(yaw * 0.5f));
    let sr = r.x;
    let cr = r.y;
    let sp = p.x;
    let cp = p.y;
    let sy = y.x;
    let cy = y.y;
    return vec4<f32>(
        o(o(cr * cp) * cy) + o(o(sr * sp) * sy),
        o(o(sr * cp) * cy) - o(o(cr * sp) * sy),
        o(o(cr * sp) * cy) + o(o(sr * cp) * sy),
        o(o(cr * cp) * sy) - o(o(sr * sp) * cy),
    );
}

// ---- cascade: px4 (kernel/cascades/px4.rs) -------------------------------

// Gain i of the particle (config::px4::PARAMS order).
fn p4_gain(fp: ptr<function, FlightParams>, i: u32) -> f32 {
    return (*fp).firmware[i / 4u][i % 4u];
}

fn p4_clamp(v: f32, lo: f32, hi: f32) -> f32 {
    return min(max(v, lo), hi);
}

// VehicleAngularVelocity's filters (twin of px4::gyro_filters): rates in
// [0], the D term's input in [1].
fn p4_gyro_filters(fp: ptr<function, FlightParams>, s: ptr<function, array<f32, FIRMWARE_SLOTS>>, raw: vec3<f32>, first: bool) -> array<vec3<f32>, 2> {
    let g = (*fp).px4[PX4_GYRO];
    let dg = (*fp).px4[PX4_DGYRO];
    var rate: vec3<f32>;
    var accel: vec3<f32>;
    for (var i = 0u; i < 3u; i++) {
        if (first) {
            let d = raw[i] * dg[2];
            (*s)[P4_GYRO_LPF + 2u * i] = d;
            (*s)[P4_GYRO_LPF + 2u * i + 1u] = d;
            (*s)[P4_GYRO_PREV + i] = raw[i];
            (*s)[P4_DGYRO_LPF + i] = 0.0f;
        }
        let diff = o(raw[i] - (*s)[P4_GYRO_PREV + i]) * dg[1];
        (*s)[P4_GYRO_PREV + i] = raw[i];
        let y0 = (*s)[P4_DGYRO_LPF + i];
        let y = y0 + dg[0] * o(diff - y0);
        (*s)[P4_DGYRO_LPF + i] = y;
        accel[i] = y;
        let d1 = (*s)[P4_GYRO_LPF + 2u * i];
        let d2 = (*s)[P4_GYRO_LPF + 2u * i + 1u];
        let d0 = o(raw[i] - d1 * g[2]) - d2 * g[3];
        rate[i] = o(d0 * g[0] + d1 * g[1]) + d2 * g[0];
        (*s)[P4_GYRO_LPF + 2u * i + 1u] = d1;
        (*s)[P4_GYRO_LPF + 2u * i] = d0;
    }
    return array<vec3<f32>, 2>(rate, accel);
}

// BlockDerivative of the velocity (twin of px4::velocity_derivative).
fn p4_velocity_derivative(fp: ptr<function, FlightParams>, s: ptr<function, array<f32, FIRMWARE_SLOTS>>, vel: vec3<f32>, first: bool) -> vec3<f32> {
    let v = (*fp).px4[PX4_VELD];
    var out: vec3<f32>;
    for (var i = 0u; i < 3u; i++) {
        var y = 0.0f;
        if (!first) {
            let d = o(vel[i] - (*s)[P4_VEL_PREV + i]) * v[2];
            y = v[0] * d + v[1] * (*s)[P4_VEL_DOT + i];
        }
        (*s)[P4_VEL_PREV + i] = vel[i];
        (*s)[P4_VEL_DOT + i] = y;
        out[i] = y;
    }
    return out;
}

// ControlMath::limitTilt against world z (twin of px4::limit_tilt).
fn p4_limit_tilt(body: vec3<f32>, max_angle: f32) -> vec3<f32> {
    let angle = min(facos(body[2]), max_angle);
    let tiny = o(body[0] * body[0] + body[1] * body[1]) < FLT_EPSILON;
    let rx = select(body[0], 1.0f, tiny);
    let n = fsqrt(o(rx * rx + body[1] * body[1]));
    let sc = sincos(angle);
    return vec3<f32>(sc.x * (rx / n), sc.x * (body[1] / n), sc.y);
}

// What thrustToAttitude gives (twin of px4::thrust_to_attitude).
struct P4Attitude {
    q: vec4<f32>,
    collective: f32,
    tilt: vec2<f32>,
}

fn p4_thrust_to_attitude(thr: vec3<f32>, yaw: f32, yaw_now: f32) -> P4Attitude {
    var bz = vec3<f32>(-thr[0], -thr[1], -thr[2]);
    let zero = q_dot3(bz, bz) < FLT_EPSILON;
    bz[2] = select(bz[2], 1.0f, zero);
    bz = q_normalized3(bz);
    let ysc = sincos(yaw);
    let sy = ysc.x;
    let cy = ysc.y;
    var bx = vec3<f32>(cy * bz[2], sy * bz[2], -(sy * bz[1]) - cy * bz[0]);
    let inverted = bz[2] < 0.0f;
    bx = vec3<f32>(select(bx[0], -bx[0], inverted), select(bx[1], -bx[1], inverted), select(bx[2], -bx[2], inverted));
    let level = abs(bz[2]) < 0.000001f;
    bx = vec3<f32>(select(bx[0], 0.0f, level), select(bx[1], 0.0f, level), select(bx[2], 1.0f, level));
    bx = q_normalized3(bx);
    let by = q_cross(bz, bx);
    let q = q_from_columns(bx, by, bz);
    let collective = -fsqrt(q_dot3(thr, thr));
    let nsc = sincos(yaw_now);
    let fwd = bz[0] * nsc.y + bz[1] * nsc.x;
    let side = bz[1] * nsc.y - bz[0] * nsc.x;
    let roll = fasin(-side);
    let pitch = fasin(fwd / fsqrt(1.0f - side * side));
    return P4Attitude(q, collective, vec2<f32>(roll, pitch));
}

// The position loop (twin of px4::position_loop).
fn p4_position_loop(fp: ptr<function, FlightParams>, s: ptr<function, array<f32, FIRMWARE_SLOTS>>, bad: ptr<function, bool>, pos: vec3<f32>, vel: vec3<f32>, setpoint: vec3<f32>, yaw_sp: f32, yaw_now: f32, first: bool, velocity: bool) {
    let lim = (*fp).px4[PX4_LIMITS];
    let th = (*fp).px4[PX4_THRUST];
    let thr_min = th[0];
    let thr_max = th[1];
    let hover = th[2];
    let margin = th[3];
    let decouple = (*fp).px4[PX4_VELD][3] != 0.0f;
    let dt = (*fp).dt_pos;
    let g = (*fp).px4[PX4_REF_FF][3];
    let vel_dot = p4_velocity_derivative(fp, s, vel, first);
    let kp = vec3<f32>(p4_gain(fp, P4_XY_P), p4_gain(fp, P4_XY_P), p4_gain(fp, P4_Z_P));
    let vp = vec3<f32>(p4_gain(fp, P4_XY_VEL_P), p4_gain(fp, P4_XY_VEL_P), p4_gain(fp, P4_Z_VEL_P));
    let vi = vec3<f32>(p4_gain(fp, P4_XY_VEL_P + 1u), p4_gain(fp, P4_XY_VEL_P + 1u), p4_gain(fp, P4_Z_VEL_P + 1u));
    let vd = vec3<f32>(p4_gain(fp, P4_XY_VEL_P + 2u), p4_gain(fp, P4_XY_VEL_P + 2u), p4_gain(fp, P4_Z_VEL_P + 2u));
    var vel_sp: vec3<f32>;
    for (var i = 0u; i < 3u; i++) {
        if (velocity) {
            vel_sp[i] = setpoint[i];
        } else {
            vel_sp[i] = (setpoint[i] - pos[i]) * kp[i];
        }
    }
    let n = fsqrt(vel_sp[0] * vel_sp[0] + vel_sp[1] * vel_sp[1]);
    let over = lim[0] < n;
    for (var i = 0u; i < 2u; i++) {
        vel_sp[i] = select(vel_sp[i], (vel_sp[i] / n) * lim[0], over);
    }
    vel_sp[2] = p4_clamp(vel_sp[2], -lim[1], lim[2]);
    (*s)[P4_VEL_INT + 2u] = p4_clamp((*s)[P4_VEL_INT + 2u], -g, g);
    var err: vec3<f32>;
    var acc: vec3<f32>;
    for (var i = 0u; i < 3u; i++) {
        err[i] = vel_sp[i] - vel[i];
        acc[i] = o(err[i] * vp[i] + (*s)[P4_VEL_INT + i]) - vel_dot[i] * vd[i];
    }
    var z_force = -g;
    if (!decouple) {
        z_force = -g + acc[2];
    }
    var body = q_normalized3(vec3<f32>(-acc[0], -acc[1], -z_force));
    body = p4_limit_tilt(body, lim[3]);
    let thr_ned_z = acc[2] * (hover / g) - hover;
    let collective = min(thr_ned_z / body[2], -thr_min);
    var thr = vec3<f32>(body[0] * collective, body[1] * collective, body[2] * collective);
    let low = -thr_min <= thr[2] && 0.0f <= err[2];
    let high = thr[2] <= -thr_max && err[2] <= 0.0f;
    err[2] = select(err[2], 0.0f, low || high);
    let xy_norm = fsqrt(thr[0] * thr[0] + thr[1] * thr[1]);
    let max_sq = thr_max * thr_max;
    let kept = min(xy_norm, margin);
    thr[2] = max(thr[2], -fsqrt(max_sq - kept * kept));
    let xy_max_sq = max_sq - thr[2] * thr[2];
    let xy_max = select(0.0f, fsqrt(xy_max_sq), 0.0f < xy_max_sq);
    let cut = xy_max < xy_norm;
    for (var i = 0u; i < 2u; i++) {
        thr[i] = select(thr[i], (thr[i] / xy_norm) * xy_max, cut);
    }
    let to_acc = g / hover;
    let produced = vec2<f32>(thr[0] * to_acc, thr[1] * to_acc);
    let arw = 2.0f / vp[0];
    let limit = (produced[0] * produced[0] + produced[1] * produced[1]) < (acc[0] * acc[0] + acc[1] * acc[1]);
    for (var i = 0u; i < 2u; i++) {
        let limited = select(acc[i], produced[i], limit);
        err[i] = err[i] - arw * o(acc[i] - limited);
    }
    for (var i = 0u; i < 3u; i++) {
        let e = select(err[i], 0.0f, non_finite(err[i]));
        (*s)[P4_VEL_INT + i] = (*s)[P4_VEL_INT + i] + o(e * vi[i]) * dt;
    }
    *bad = *bad || non_finite(thr[0]) || non_finite(thr[1]) || non_finite(thr[2]);
    let att = p4_thrust_to_attitude(thr, yaw_sp, yaw_now);
    let q = q_normalized(att.q);
    for (var i = 0u; i < 4u; i++) {
        (*s)[P4_Q_SP + i] = q[i];
    }
    (*s)[P4_THRUST_SP] = att.collective;
    (*s)[P4_TILT_SP] = att.tilt.x;
    (*s)[P4_TILT_SP + 1u] = att.tilt.y;
}

fn p4_read_quat(s: ptr<function, array<f32, FIRMWARE_SLOTS>>, at: u32) -> vec4<f32> {
    return vec4<f32>((*s)[at], (*s)[at + 1u], (*s)[at + 2u], (*s)[at + 3u]);
}

fn p4_write_quat(s: ptr<function, array<f32, FIRMWARE_SLOTS>>, at: u32, q: vec4<f32>) {
    for (var i = 0u; i < 4u; i++) {
        (*s)[at + i] = q[i];
    }
}

// setAttitudeSetpoint's reference model (twin of px4::reference_model).
fn p4_reference_model(fp: ptr<function, FlightParams>, s: ptr<function, array<f32, FIRMWARE_SLOTS>>, first: bool) {
    let q_sp = p4_read_quat(s, P4_Q_SP);
    if (first) {
        p4_write_quat(s, P4_Q_REF, q_sp);
        for (var i = 0u; i < 3u; i++) {
            (*s)[P4_OMEGA_REF + i] = 0.0f;
        }
        return;
    }
    let r = (*fp).px4[PX4_REF];
    let one_minus_a = (*fp).px4[PX4_REF_FF][0];
    let q_ref = p4_read_quat(s, P4_Q_REF);
    let q_err = q_canonical(q_mul(q_inversed(q_ref), q_sp));
    var dphi: vec3<f32>;
    for (var i = 0u; i < 3u; i++) {
        let omega = (*s)[P4_OMEGA_REF + i];
        let e = 2.0f * q_err[i + 1u];
        dphi[i] = one_minus_a * e + r[1] * omega;
        (*s)[P4_OMEGA_REF + i] = r[2] * e + r[3] * omega;
    }
    p4_write_quat(s, P4_Q_REF, q_normalized(q_mul(q_ref, q_from_axis_angle(dphi))));
}

// AttitudeControl::update (twin of px4::attitude_loop).
fn p4_attitude_loop(fp: ptr<function, FlightParams>, s: ptr<function, array<f32, FIRMWARE_SLOTS>>, q: vec4<f32>) {
    let rf = (*fp).px4[PX4_REF_FF];
    let rm = (*fp).px4[PX4_RATE_MAX];
    let ff_gain = rf[1];
    let ff_max = rf[2];
    let yaw_w = rm[3];
    let ff = ff_gain > 0.0f;
    let q_ref = p4_read_quat(s, P4_Q_REF);
    var qd = q_ref;
    if (!ff) {
        qd = p4_read_quat(s, P4_Q_SP);
    }
    let e_z = q_dcm_z(q);
    let e_z_d = q_dcm_z(qd);
    let qd_red = q_mul(q_from_two_vectors(e_z, e_z_d), q);
    let dyaw = q_canonical(q_mul(q_inversed(qd_red), qd));
    let w = p4_clamp(dyaw[0], -1.0f, 1.0f);
    let z = p4_clamp(dyaw[3], -1.0f, 1.0f);
    let cw = sincos(yaw_w * facos(w)).y;
    let sz = sincos(yaw_w * fasin(z)).x;
    qd = q_mul_yaw(qd_red, cw, sz);
    let qe = q_canonical(q_mul(q_inversed(q), qd));
    var k = vec3<f32>(p4_gain(fp, P4_ROLL_P), p4_gain(fp, P4_ROLL_P + 1u), p4_gain(fp, P4_ROLL_P + 2u));
    if (yaw_w > 1e-4f) {
        k[2] = k[2] / yaw_w;
    }
    var rate: vec3<f32>;
    for (var i = 0u; i < 3u; i++) {
        rate[i] = o(2.0f * qe[i + 1u]) * k[i];
    }
    if (ff) {
        let omega = vec3<f32>((*s)[P4_OMEGA_REF], (*s)[P4_OMEGA_REF + 1u], (*s)[P4_OMEGA_REF + 2u]);
        let w_ff = q_rotate_inverse(q, q_rotate(q_ref, omega));
        for (var i = 0u; i < 3u; i++) {
            var v = ff_gain * w_ff[i];
            if (ff_max > 0.0f) {
                v = p4_clamp(v, -ff_max, ff_max);
            }
            rate[i] = rate[i] + v;
        }
    }
    for (var i = 0u; i < 3u; i++) {
        (*s)[P4_RATE_SP + i] = p4_clamp(rate[i], -rm[i], rm[i]);
    }
}

// The mix's column j (twin of the closure in px4::allocate).
fn p4_mix_col(fp: ptr<function, FlightParams>, j: u32) -> vec4<f32> {
    return vec4<f32>((*fp).px4[PX4_MIX][j], (*fp).px4[PX4_MIX + 1u][j], (*fp).px4[PX4_MIX + 2u][j],
        (*fp).px4[PX4_MIX + 3u][j]);
}

// computeDesaturationGain (twin of px4::desaturation_gain).
fn p4_desaturation_gain(v: vec4<f32>, u: vec4<f32>, top: f32) -> f32 {
    var k_min = 0.0f;
    var k_max = 0.0f;
    for (var i = 0u; i < 4u; i++) {
        if (abs(v[i]) < FLT_EPSILON) {
            continue;
        }
        let below = u[i] < 0.0f;
        let k = -u[i] / v[i];
        k_min = select(k_min, min(k_min, k), below);
        k_max = select(k_max, max(k_max, k), below);
        let above = top < u[i];
        let k2 = (top - u[i]) / v[i];
        k_min = select(k_min, min(k_min, k2), above);
        k_max = select(k_max, max(k_max, k2), above);
    }
    return k_min + k_max;
}

// desaturateActuators (twin of px4::desaturate).
fn p4_desaturate(u: vec4<f32>, v: vec4<f32>, top: f32, increase_only: bool) -> vec4<f32> {
    let gain = p4_desaturation_gain(v, u, top);
    var out: vec4<f32>;
    for (var i = 0u; i < 4u; i++) {
        out[i] = u[i] + gain * v[i];
    }
    let gain2 = 0.5f * p4_desaturation_gain(v, out, top);
    for (var i = 0u; i < 4u; i++) {
        out[i] = out[i] + gain2 * v[i];
    }
    let skip = increase_only && gain < 0.0f;
    var res: vec4<f32>;
    for (var i = 0u; i < 4u; i++) {
        res[i] = select(out[i], u[i], skip);
    }
    return res;
}

// The allocation and its status (twin of px4::allocate).
struct P4Allocation {
    u: vec4<f32>,
    flags: vec3<f32>,
    short: bool,
}

fn p4_allocate(fp: ptr<function, FlightParams>, c_sp: vec4<f32>) -> P4Allocation {
    var u: vec4<f32>;
    for (var i = 0u; i < 4u; i++) {
        let m = (*fp).px4[PX4_MIX + i];
        u[i] = o(m[0] * c_sp[0] + m[1] * c_sp[1]) + m[3] * c_sp[3];
    }
    u = p4_desaturate(u, p4_mix_col(fp, 3u), 1.0f, true);
    u = p4_desaturate(u, p4_mix_col(fp, 0u), 1.0f, false);
    u = p4_desaturate(u, p4_mix_col(fp, 1u), 1.0f, false);
    for (var i = 0u; i < 4u; i++) {
        u[i] = u[i] + (*fp).px4[PX4_MIX + i][2] * c_sp[2];
    }
    u = p4_desaturate(u, p4_mix_col(fp, 2u), 1.0f + MINIMUM_YAW_MARGIN, false);
    u = p4_desaturate(u, p4_mix_col(fp, 3u), 1.0f, true);
    for (var i = 0u; i < 4u; i++) {
        u[i] = p4_clamp(u[i], 0.0f, 1.0f);
    }
    var miss: vec4<f32>;
    for (var j = 0u; j < 4u; j++) {
        let b = (*fp).px4[PX4_EFFECT + j];
        let got = o(o(o(b[0] * u[0] + b[1] * u[1]) + b[2] * u[2]) + b[3] * u[3]);
        miss[j] = c_sp[j] - got * (*fp).px4[PX4_SCALE][j];
    }
    let short = 1e-6f <= o(miss[0] * miss[0] + miss[1] * miss[1]) + miss[2] * miss[2];
    var flags: vec3<f32>;
    for (var i = 0u; i < 3u; i++) {
        flags[i] = select(0.0f, miss[i], short);
    }
    return P4Allocation(u, flags, short);
}

// The rate loop, allocation and thrust model (twin of px4::rate_loop).
fn p4_rate_loop(fp: ptr<function, FlightParams>, s: ptr<function, array<f32, FIRMWARE_SLOTS>>, bad: ptr<function, bool>, rates: vec3<f32>, accel: vec3<f32>) {
    let dt = (*fp).px4[PX4_DGYRO][3];
    let lim = (*fp).px4[PX4_INT_LIM];
    var torque: vec3<f32>;
    for (var i = 0u; i < 3u; i++) {
        let at = P4_ROLLRATE_P + 4u * i;
        let kk = p4_gain(fp, P4_ROLLRATE_K + i);
        let p = kk * p4_gain(fp, at);
        let ig = kk * p4_gain(fp, at + 1u);
        let d = kk * p4_gain(fp, at + 2u);
        let ff = p4_gain(fp, at + 3u);
        let sp = (*s)[P4_RATE_SP + i];
        let err = sp - rates[i];
        let int = (*s)[P4_RATE_INT + i];
        torque[i] = o(o(p * err + int) - d * accel[i]) + ff * sp;
        let flag = (*s)[P4_SAT + i];
        var e = select(err, min(err, 0.0f), FLT_EPSILON < flag);
        e = select(e, max(e, 0.0f), flag < -FLT_EPSILON);
        let f0 = e / I_FACTOR_RATE;
        let f = max(1.0f - f0 * f0, 0.0f);
        let next = int + o(o(f * ig) * e) * dt;
        let kept = p4_clamp(next, -lim[i], lim[i]);
        (*s)[P4_RATE_INT + i] = select(kept, int, non_finite(next));
    }
    let y0 = (*s)[P4_YAW_TQ];
    let y = y0 + lim[3] * o(torque[2] - y0);
    (*s)[P4_YAW_TQ] = y;
    torque[2] = y;
    *bad = *bad || non_finite(torque[0]) || non_finite(torque[1]) || non_finite(torque[2]);
    let a = p4_allocate(fp, vec4<f32>(torque[0], torque[1], torque[2], (*s)[P4_THRUST_SP]));
    for (var i = 0u; i < 3u; i++) {
        (*s)[P4_SAT + i] = a.flags[i];
        (*s)[P4_TORQUE + i] = torque[i];
    }
    (*s)[P4_SATURATED] = select(0.0f, 1.0f, a.short);
    for (var i = 0u; i < 4u; i++) {
        (*s)[P4_MOTORS + i] = thrust_model(fp, a.u[i]);
    }
}

// An Offboard attitude setpoint with the hover thrust (twin of
// px4::attitude_setpoint).
fn p4_attitude_setpoint(fp: ptr<function, FlightParams>, s: ptr<function, array<f32, FIRMWARE_SLOTS>>, r: vec4<f32>) {
    let q = q_normalized(q_from_euler(r.x, -r.y, -r.w));
    p4_write_quat(s, P4_Q_SP, q);
    (*s)[P4_THRUST_SP] = -(*fp).px4[PX4_THRUST][2];
    (*s)[P4_TILT_SP] = r.x;
    (*s)[P4_TILT_SP + 1u] = -r.y;
}

// One base tick of PX4's cascade (twin of px4::command): the record for
// the step and the tick's motors and state.
fn px4_command(fp: ptr<function, FlightParams>, st: ptr<function, FlightState>, state: array<f32, 12>, sensed: array<f32, 7>, r: vec4<f32>, k: u32, tick: ptr<function, CfTick>) -> CascadeOut {
    var s = (*st).firmware;
    var bad = false;
    let first = k == 0u;
    let gyro = vec3<f32>(cf_motion(fp, 2u, state[9], k), -cf_motion(fp, 3u, state[10], k), -cf_motion(fp, 4u, state[11], k));
    let filtered = p4_gyro_filters(fp, &s, gyro, first);
    let pos_tick = k % (*fp).every_pos == 0u;
    let level = (*fp).level;
    if (pos_tick && level == LEVEL_ATTITUDE) {
        p4_attitude_setpoint(fp, &s, r);
    }
    if (pos_tick && (level == LEVEL_POSITION || level == LEVEL_VELOCITY)) {
        let pos = vec3<f32>(o(r.x + sensed[0]), -o(r.y + sensed[1]), -o(r.z + sensed[2]));
        let vel = vec3<f32>(cf_motion(fp, 0u, state[6], k), -cf_motion(fp, 1u, state[7], k), -sensed[6]);
        p4_position_loop(fp, &s, &bad, pos, vel, vec3<f32>(r.x, -r.y, -r.z), -r.w, -sensed[5], first, level == LEVEL_VELOCITY);
    }
    if (level == LEVEL_RATE) {
        s[P4_RATE_SP] = r.x;
        s[P4_RATE_SP + 1u] = -r.y;
        s[P4_RATE_SP + 2u] = -r.w;
        s[P4_THRUST_SP] = -(*fp).px4[PX4_THRUST][2];
        s[P4_TILT_SP] = state[3];
        s[P4_TILT_SP + 1u] = -state[4];
    } else if (k % (*fp).every_att == 0u) {
        let q = q_from_euler(sensed[3], -sensed[4], -sensed[5]);
        if (pos_tick) {
            p4_reference_model(fp, &s, first);
        }
        p4_attitude_loop(fp, &s, q);
    }
    if (k % (*fp).every_rate == 0u) {
        p4_rate_loop(fp, &s, &bad, filtered[0], filtered[1]);
    }
    (*tick).motors = vec4<f32>(s[P4_MOTORS], s[P4_MOTORS + 1u], s[P4_MOTORS + 2u], s[P4_MOTORS + 3u]);
    (*tick).s = s;
    (*tick).bad = bad;
    (*tick).saturated = 0.0f < s[P4_SATURATED];
    let phi_d = s[P4_TILT_SP];
    let theta_d = -s[P4_TILT_SP + 1u];
    return CascadeOut(
        vec4<f32>(0.0f, 0.0f, 0.0f, 0.0f),
        array<f32, 6>(-sensed[0], -sensed[1], -sensed[2], phi_d - sensed[3], theta_d - sensed[4], r.w - sensed[5]),
        array<f32, 6>(-state[6], -state[7], -sensed[6], -state[9], -state[10], -state[11]),
        array<f32, 6>(theta_d, phi_d, -s[P4_THRUST_SP], s[P4_TORQUE], s[P4_TORQUE + 1u], s[P4_TORQUE + 2u]),
    );
}

// ---- step (kernel/flight.rs) --------------------------------------------

fn inside(fp: ptr<function, FlightParams>, state: array<f32, 12>, epsi: f32) -> bool {
    var finite = true;
    finite = finite && !non_finite(state[0]);
    finite = finite && !non_finite(state[1]);
    finite = finite && !non_finite(state[2]);
    finite = finite && !non_finite(state[3]);
    finite = finite && !non_finite(state[4]);
    finite = finite && !non_finite(state[5]);
    finite = finite && !non_finite(state[6]);
    finite = finite && !non_finite(state[7]);
    finite = finite && !non_finite(state[8]);
    finite = finite && !non_finite(state[9]);
    finite = finite && !non_finite(state[10]);
    finite = finite && !non_finite(state[11]);
    return finite
        && abs(state[3]) < (*fp).tilt_bound
        && abs(state[4]) < (*fp).tilt_bound
        && abs(state[0]) <= (*fp).pos_bound
        && abs(state[1]) <= (*fp).pos_bound
        && abs(state[2]) <= (*fp).pos_bound
        && abs(epsi) <= (*fp).yaw_bound;
}

// The tracked axes' errors at the flight's level, measured − setpoint
// (twin of kernel::flight::tracked); only PX4's flights leave the
// position level.
fn tracked(fp: ptr<function, FlightParams>, state: array<f32, 12>, t: f32, psi_rel: f32) -> vec4<f32> {
    if (!PX4 || (*fp).level == LEVEL_POSITION) {
        return vec4<f32>(state[0], state[1], state[2], psi_rel);
    }
    let level = (*fp).level;
    if (level == LEVEL_VELOCITY) {
        return vec4<f32>(state[6] - reference(fp, 0u, t), state[7] - reference(fp, 1u, t), state[8] - reference(fp, 2u, t), psi_rel);
    }
    if (level == LEVEL_ATTITUDE) {
        return vec4<f32>(state[3] - reference(fp, 0u, t), state[4] - reference(fp, 1u, t), state[8], psi_rel);
    }
    return vec4<f32>(state[9] - reference(fp, 0u, t), state[10] - reference(fp, 1u, t), state[8], state[11] - reference(fp, 3u, t));
}

// The yaw error the envelope bounds: none at the rate level.
fn tracked_yaw(fp: ptr<function, FlightParams>, e: vec4<f32>) -> f32 {
    if (PX4 && (*fp).level == LEVEL_RATE) {
        return 0.0f;
    }
    return e.w;
}

fn diverge(fp: ptr<function, FlightParams>, st: ptr<function, FlightState>, k: u32) {
    (*st).status = DIVERGED;
    (*st).diverged_at = k;
    (*st).cost = PENALTY * o(2.0f - o(f32(k) / f32((*fp).n_steps)));
}

// The weighted ITAE so far: a finished flight's cost, and the running cost
// pruning compares (never decreasing: non-negative terms, monotone rounding).
fn weighted_itae(fp: ptr<function, FlightParams>, st: ptr<function, FlightState>) -> f32 {
    let w = (*fp).weights;
    let i0 = (*st).itae[0] + (*st).block[0];
    let i1 = (*st).itae[1] + (*st).block[1];
    let i2 = (*st).itae[2] + (*st).block[2];
    let i3 = (*st).itae[3] + (*st).block[3];
    let i4 = (*st).itae[4] + (*st).block[4];
    let i5 = (*st).itae[5] + (*st).block[5];
    let cost = o(o(o(o(o(w[0] * i0 + w[1] * i1) + w[2] * i2) + w[3] * i3) + w[4] * i4) + w[5] * i5);
    if ((CRAZYFLIE || PX4) && (*fp).penalties != 0u) {
        return o(cost + penalty(fp, st));
    }
    return cost;
}

// The cost penalties so far (twin of kernel::flight::penalty).
fn penalty(fp: ptr<function, FlightParams>, st: ptr<function, FlightState>) -> f32 {
    var over = 0.0f;
    for (var i = 0u; i < 4u; i++) {
        let row = (*fp).overshoot[i];
        if (row[0] != 0.0f) {
            over = over + max((*st).firmware[FW_OVERSHOOT + i] - row[1], 0.0f);
        }
    }
    let base = o(o(over * (*fp).penalty[0]) + (*st).firmware[FW_PENALTY_TIME]);
    let w = (*fp).penalty_step;
    if (w[0] == 0.0f && w[1] == 0.0f) {
        return base;
    }
    var rise = 0.0f;
    var swings = 0.0f;
    for (var i = 0u; i < 4u; i++) {
        if ((*fp).overshoot[i][0] != 0.0f) {
            rise = rise + (*st).firmware[FW_RISE + i];
            swings = swings + max(abs((*st).firmware[FW_CROSSINGS + i]) - 1.0f, 0.0f);
        }
    }
    return o(base + o(o(rise * w[0]) + swings * w[1]));
}

// One step's part of the penalties (twin of kernel::flight::penalize).
fn penalize(fp: ptr<function, FlightParams>, st: ptr<function, FlightState>, t: f32, saturated: bool, state: array<f32, 12>, errs: vec4<f32>) {
    for (var i = 0u; i < 4u; i++) {
        let row = (*fp).overshoot[i];
        let sign = row[0];
        if (sign != 0.0f && t >= (*fp).reference[i][2]) {
            let v = sign * errs[i];
            let slot = FW_OVERSHOOT + i;
            let peak = max((*st).firmware[slot], v);
            (*st).firmware[slot] = peak;
            let rising = row[2] <= peak && peak < row[3];
            (*st).firmware[FW_RISE + i] = (*st).firmware[FW_RISE + i] + select(0.0f, (*fp).dt, rising);
            let n = (*st).firmware[FW_CROSSINGS + i];
            let up = row[1] < v && n <= 0.0f;
            let down = v < -row[1] && 0.0f < n;
            (*st).firmware[FW_CROSSINGS + i] = select(select(n, -n - 1.0f, down), 1.0f - n, up);
        }
    }
    let w = (*fp).penalty;
    let tilted = w[3] < max(abs(state[3]), abs(state[4]));
    let add = select(0.0f, w[1], saturated) + select(0.0f, w[2], tilted);
    (*st).firmware[FW_PENALTY_TIME] = (*st).firmware[FW_PENALTY_TIME] + add;
}

// Every PRUNE_EVERY steps before the horizon: a flying flight whose running
// cost reached its threshold stops, PRUNED, with that cost.
fn prune_check(fp: ptr<function, FlightParams>, st: ptr<function, FlightState>, threshold: f32) {
    if ((*st).status != FLYING || (*st).step % PRUNE_EVERY != 0u || (*st).step >= (*fp).n_steps) {
        return;
    }
    let running = weighted_itae(fp, st);
    if (running >= threshold) {
        (*st).status = PRUNED;
        (*st).diverged_at = (*st).step;
        (*st).cost = running;
    }
}

fn finish(fp: ptr<function, FlightParams>, st: ptr<function, FlightState>) {
    let t = o(f32((*fp).n_steps) * (*fp).dt);
    let rpsi = reference(fp, 3u, t);
    let e = tracked(fp, (*st).rel_state, t, (*st).rel_state[5] - rpsi);
    if (!inside(fp, (*st).rel_state, tracked_yaw(fp, e))) {
        diverge(fp, st, (*fp).n_steps);
        return;
    }
    let cost = weighted_itae(fp, st);
    if (non_finite(cost) || cost >= PENALTY) {
        diverge(fp, st, (*fp).n_steps);
        return;
    }
    (*st).status = FINISHED;
    (*st).cost = cost;
}

// Twin of kernel::flight::Drive (without ω², which only the CPU's recorded
// sample reads).
struct Drive {
    lag: bool,
    airframe: bool,
    u: vec4<f32>,
    omega_cmd: vec4<f32>,
    inv_m: f32,
    inv_j: vec3<f32>,
    air: Air,
}

// One step, by phase, as kernel::flight::step: the envelope, sense, cascade,
// the command check, drive, integrate, accumulate.
fn step(fp: ptr<function, FlightParams>, g0: u32, st: ptr<function, FlightState>) {
    let k = (*st).step;
    let t = o(f32(k) * (*fp).dt);
    let state = (*st).rel_state;
    let rpsi = reference(fp, 3u, t);
    // ψ in error coordinates (ψ is integrated absolutely; the others relative).
    let psi_rel = state[5] - rpsi;
    let errs = tracked(fp, state, t, psi_rel);
    if (!inside(fp, state, tracked_yaw(fp, errs))) {
        diverge(fp, st, k);
        return;
    }
    let noise = NOISE && (*fp).noise != 0u;
    let sensed = sense(fp, state, k, noise);
    var psi_ctrl = psi_rel;
    if (noise) {
        psi_ctrl = sensed[5] - rpsi;
    }
    let rated = AIRFRAME && (*fp).airframe != 0u;
    let px4 = PX4 && (*fp).cascade == CASCADE_PX4;
    let firmware = px4 || (CRAZYFLIE && (*fp).cascade == CASCADE_CRAZYFLIE);
    var cmd: CascadeOut;
    var tick: CfTick;
    if (firmware) {
        let r = vec4<f32>(reference(fp, 0u, t), reference(fp, 1u, t), reference(fp, 2u, t), rpsi);
        if (px4) {
            cmd = px4_command(fp, st, state, sensed, r, k, &tick);
        } else {
            cmd = cf_command(fp, st, state, sensed, r, k, &tick);
        }
        if (tick.bad) {
            diverge(fp, st, k);
            return;
        }
    } else if (rated) {
        cmd = paper_command(fp, g0, st, sensed, psi_ctrl, k % (*fp).every_pos == 0u, k % (*fp).every_att == 0u);
    } else {
        cmd = paper_command(fp, g0, st, sensed, psi_ctrl, true, true);
    }
    // A non-finite command ends the flight before the ω² clamp (min/max of
    // NaN is the implementation's; twin of kernel::flight::step).
    if (non_finite(cmd.u[0]) || non_finite(cmd.u[1]) || non_finite(cmd.u[2]) || non_finite(cmd.u[3])
        || non_finite(cmd.u[4]) || non_finite(cmd.u[5])) {
        diverge(fp, st, k);
        return;
    }
    var dr: Drive;
    if (firmware) {
        dr = drive_motors(fp, st, t, tick.motors);
    } else {
        dr = drive(fp, st, t, cmd.u);
    }
    let d = integrate(fp, st, state, dr, k);
    if ((*st).status != FLYING) {
        return;
    }
    if (firmware) {
        // The cascade's state after the tick (twin of crazyflie::update).
        (*st).firmware = tick.s;
        if ((*fp).penalties != 0u) {
            penalize(fp, st, t, tick.saturated, state, errs);
        }
    }
    accumulate(fp, st, t, k, cmd, d, state, errs);
    (*st).step = k + 1u;
}

// What the controller measures (twin of kernel::flight::sense).
fn sense(fp: ptr<function, FlightParams>, state: array<f32, 12>, k: u32, noise: bool) -> array<f32, 7> {
    var sensed = array<f32, 7>(state[0], state[1], state[2], state[3], state[4], state[5], state[8]);
    if (noise) {
        let seed = (*fp).noise_seed;
        let sigma = (*fp).noise_sigma;
        sensed[0] = noisy(state[0], sigma[0], seed, k, 0u);
        sensed[1] = noisy(state[1], sigma[1], seed, k, 1u);
        sensed[2] = noisy(state[2], sigma[2], seed, k, 2u);
        sensed[3] = noisy(state[3], sigma[3], seed, k, 3u);
        sensed[4] = noisy(state[4], sigma[4], seed, k, 4u);
        sensed[5] = noisy(state[5], sigma[5], seed, k, 5u);
        sensed[6] = noisy(state[8], sigma[6], seed, k, 6u);
    }
    return sensed;
}

// The mixer, the rotors, the step's payload, wind and drag (twin of
// kernel::flight::drive).
fn drive(fp: ptr<function, FlightParams>, st: ptr<function, FlightState>, t: f32, u: array<f32, 6>) -> Drive {
    let thrust = o((*fp).mass_ctrl * (*fp).g) + u[2];
    let on_airframe = AIRFRAME && (*fp).airframe != 0u;
    var lag = false;
    var u_applied: vec4<f32>;
    var omega_cmd: vec4<f32>;
    if (on_airframe) {
        // The airframe's allocation, motor command and lag (kernel::airframe::actuate);
        // omega_cmd carries the rotors' new outputs.
        // Each rotor's thrust demand: the firmware's allocation inverse
        // (kernel::airframe::rotor_demand).
        let demand = mat4_vec((*fp).mix, vec4<f32>(thrust, u[3], u[4], u[5]));
        let goal = rotor_target(fp, motor_command(fp, demand));
        omega_cmd = rotor_lag(fp, (*st).rotor, goal);
        u_applied = applied(fp, omega_cmd);
    } else {
        let omega_sq = omega_sq_command(fp, thrust, u[3], u[4], u[5]);
        lag = LAG && (*fp).inv_motor_tau != 0.0f;
        // Without lag the rotors are at their command; with it, at their state.
        omega_cmd = omega_sq;
        if (lag) {
            omega_cmd = vec4<f32>(fsqrt(omega_sq.x), fsqrt(omega_sq.y), fsqrt(omega_sq.z), fsqrt(omega_sq.w));
            u_applied = forces(fp, square4((*st).rotor));
        } else {
            u_applied = forces(fp, omega_sq);
        }
    }
    return with_air(fp, t, lag, on_airframe, u_applied, omega_cmd);
}

// The firmware's own motor commands through the airframe's rotors (twin of
// kernel::flight::drive with motors: kernel::airframe::actuate_commands).
fn drive_motors(fp: ptr<function, FlightParams>, st: ptr<function, FlightState>, t: f32, motors: vec4<f32>) -> Drive {
    let next = rotor_lag(fp, (*st).rotor, rotor_target(fp, motors));
    return with_air(fp, t, false, true, applied(fp, next), next);
}

// The step's payload, wind and drag around the actuation.
fn with_air(fp: ptr<function, FlightParams>, t: f32, lag: bool, on_airframe: bool, u_applied: vec4<f32>, omega_cmd: vec4<f32>) -> Drive {
    let pay = t >= (*fp).t_payload;
    let inv_m = select((*fp).inv_m, (*fp).inv_m_pay, pay);
    let inv_j = vec3<f32>(
        select((*fp).inv_jx, (*fp).inv_jx_pay, pay),
        select((*fp).inv_jy, (*fp).inv_jy_pay, pay),
        select((*fp).inv_jz, (*fp).inv_jz_pay, pay),
    );
    let none = vec3<f32>(0.0f, 0.0f, 0.0f);
    var air = Air(false, none, 0.0f, false, none);
    if (AIR && (*fp).air != 0u) {
        air = Air(true, vec3<f32>(wind(fp, 0u, t), wind(fp, 1u, t), wind(fp, 2u, t)), o((*fp).drag_translational * inv_m), false, none);
    }
    let imp = (*fp).impulse;
    if (AIR && (*fp).impulse_on != 0u && t >= imp[3] && t < imp[4]) {
        air.kick = true;
        air.torque = vec3<f32>(imp[0], imp[1], imp[2]);
    }
    return Drive(lag, on_airframe, u_applied, omega_cmd, inv_m, inv_j, air);
}

// One RK4 step with the input held, back in error coordinates; a result that
// is not finite is not taken: the flight freezes at its last finite state,
// diverged after this step (twin of kernel::flight::integrate). Returns the
// step's reference increments x, y, z, ψ.
fn integrate(fp: ptr<function, FlightParams>, st: ptr<function, FlightState>, state: array<f32, 12>, dr: Drive, k: u32) -> vec4<f32> {
    var next: array<f32, 12>;
    var rotor_next = (*st).rotor;
    if (dr.lag) {
        let both = rk4_lag(fp, state, (*st).rotor, dr.omega_cmd, dr.inv_m, dr.inv_j, dr.air);
        next = both.s;
        rotor_next = both.w;
    } else {
        next = rk4(fp, state, dr.u, dr.inv_m, dr.inv_j, dr.air);
        if (dr.airframe) {
            rotor_next = dr.omega_cmd;
        }
    }
    let d = vec4<f32>(
        reference_increment(fp, 0u, k),
        reference_increment(fp, 1u, k),
        reference_increment(fp, 2u, k),
        reference_increment(fp, 3u, k),
    );
    // Below the position level the position is flown absolutely.
    if (!PX4 || (*fp).level == LEVEL_POSITION) {
        next[0] = next[0] - d.x;
        next[1] = next[1] - d.y;
        next[2] = next[2] - d.z;
    }
    var bad_next = non_finite(rotor_next.x) || non_finite(rotor_next.y)
        || non_finite(rotor_next.z) || non_finite(rotor_next.w);
    bad_next = bad_next || non_finite(next[0]) || non_finite(next[1]) || non_finite(next[2]);
    bad_next = bad_next || non_finite(next[3]) || non_finite(next[4]) || non_finite(next[5]);
    bad_next = bad_next || non_finite(next[6]) || non_finite(next[7]) || non_finite(next[8]);
    bad_next = bad_next || non_finite(next[9]) || non_finite(next[10]) || non_finite(next[11]);
    if (bad_next) {
        diverge(fp, st, k + 1u);
        (*st).step = k + 1u;
        return d;
    }
    (*st).rotor = rotor_next;
    (*st).rel_state = next;
    return d;
}

// Integrators, derivative filters, prefilter and the ITAE's block (twin of
// kernel::flight::accumulate).
fn accumulate(fp: ptr<function, FlightParams>, st: ptr<function, FlightState>, t: f32, k: u32, cmd: CascadeOut, d: vec4<f32>, state: array<f32, 12>, errs: vec4<f32>) {
    if ((CRAZYFLIE && (*fp).cascade == CASCADE_CRAZYFLIE) || (PX4 && (*fp).cascade == CASCADE_PX4)) {
        // A firmware cascade's update is the step's (above).
    } else if (AIRFRAME && (*fp).airframe != 0u) {
        paper_update(st, cmd, k % (*fp).every_pos == 0u, (*fp).dt_pos, k % (*fp).every_att == 0u, (*fp).dt_att);
        // Every command held for the next step (twin of update_rated).
        for (var i = 0u; i < 6u; i++) {
            (*st).hold[i] = cmd.u[i];
        }
    } else {
        paper_update(st, cmd, true, (*fp).dt, true, (*fp).dt);
    }
    let dt = (*fp).dt;
    (*st).pref[0] = cmd.q.x - d.x;
    (*st).pref[1] = cmd.q.y - d.y;
    (*st).pref[2] = cmd.q.z - d.z;
    (*st).pref[3] = cmd.q.w - d.w;

    let t_dt = o(t * dt);
    (*st).block[0] = (*st).block[0] + t_dt * abs(errs.x);
    (*st).block[1] = (*st).block[1] + t_dt * abs(errs.y);
    (*st).block[2] = (*st).block[2] + t_dt * abs(errs.z);
    (*st).block[3] = (*st).block[3] + t_dt * abs(cmd.u[1] - state[3]);
    (*st).block[4] = (*st).block[4] + t_dt * abs(cmd.u[0] - state[4]);
    (*st).block[5] = (*st).block[5] + t_dt * abs(errs.w);
    if ((k + 1u) % ITAE_BLOCK == 0u) {
        (*st).itae[0] = (*st).itae[0] + (*st).block[0];
        (*st).itae[1] = (*st).itae[1] + (*st).block[1];
        (*st).itae[2] = (*st).itae[2] + (*st).block[2];
        (*st).itae[3] = (*st).itae[3] + (*st).block[3];
        (*st).itae[4] = (*st).itae[4] + (*st).block[4];
        (*st).itae[5] = (*st).itae[5] + (*st).block[5];
        (*st).block[0] = 0.0f;
        (*st).block[1] = 0.0f;
        (*st).block[2] = 0.0f;
        (*st).block[3] = 0.0f;
        (*st).block[4] = 0.0f;
        (*st).block[5] = 0.0f;
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let invocation = gid.x + gid.y * nwg.x * WORKGROUP_SIZE;
    if (invocation >= dispatch.count) {
        return;
    }
    let local = live[invocation];
    let slot = dispatch.first_slot + local;
    var fp = params[slot / dispatch.particles];
    let particle = slot % dispatch.particles;
    if (PER_PARTICLE) {
        // The twin of `ParticleController::apply` (and of `PerLane` on the CPU).
        fp.pid = controllers[particle].pid;
        fp.anfis = controllers[particle].anfis;
        if (CRAZYFLIE || PX4) {
            fp.firmware = controllers[particle].firmware;
        }
    }
    let g0 = particle * GAINS_STRIDE;
    var st = states[local];
    // The host clears the states; a flight at step 0 starts from rest
    // (idempotent: a flight that diverges at step 0 stays at step 0).
    if (st.step == 0u) {
        st = init_state(&fp);
    }
    let end = min(st.step + dispatch.steps, fp.n_steps);
    // The one loop: at most `dispatch.steps` iterations per invocation.
    var threshold = 0.0f;
    if (PRUNE) {
        threshold = thresholds[local];
    }
    while (st.status == FLYING && st.step < end) {
        step(&fp, g0, &st);
        if (PRUNE) {
            prune_check(&fp, &st, threshold);
        }
    }
    if (st.status == FLYING && st.step == fp.n_steps) {
        finish(&fp, &st);
    }
    states[local] = st;
    results[local] = vec4<u32>(bitcast<u32>(st.cost), st.status, st.step, st.diverged_at);
}
