// The replay kernel: one invocation flies one (hypothesis, window) pair of
// an identification open loop, driven by a flight log's motor commands.
// CPU twin: src/kernel/replay.rs (keep in sync: every expression in the
// same order). Compiled after shaders/generated.wgsl and shaders/flight.wgsl,
// whose airframe and RK4 functions it flies (its own bindings start at 10;
// `dispatch` at binding 3 is flight.wgsl's uniform, which o() reads).

@group(0) @binding(10) var<storage, read> replay_params: array<FlightParams>;
@group(0) @binding(11) var<storage, read> replay_hyps: array<ReplayHypothesis>;
@group(0) @binding(12) var<storage, read> replay_windows: array<ReplayWindow>;
@group(0) @binding(13) var<storage, read> replay_samples: array<ReplaySample>;
@group(0) @binding(14) var<storage, read_write> replay_costs: array<f32>;

// Twin of kernel::replay::delayed.
fn sample_cmd(i: u32, frac: f32) -> vec4<f32> {
    let c = replay_samples[i].cmd;
    let b = replay_samples[i - 1u].cmd;
    return vec4<f32>(
        o(c[0] + o(frac * o(b[0] - c[0]))),
        o(c[1] + o(frac * o(b[1] - c[1]))),
        o(c[2] + o(frac * o(b[2] - c[2]))),
        o(c[3] + o(frac * o(b[3] - c[3]))),
    );
}

// Twin of kernel::replay::replay. Invocations are hypothesis-major:
// pair = hypothesis × windows + window (dispatch.particles = windows).
@compute @workgroup_size(WORKGROUP_SIZE)
fn replay(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let pair = dispatch.first_slot + gid.x + gid.y * nwg.x * WORKGROUP_SIZE;
    if (pair >= dispatch.first_slot + dispatch.count) {
        return;
    }
    let hi = pair / dispatch.particles;
    var fp = replay_params[hi];
    let h = replay_hyps[hi];
    let w = replay_windows[pair % dispatch.particles];
    var air: Air;
    air.on = fp.air != 0u;
    air.wind = vec3<f32>(0.0f, 0.0f, 0.0f);
    air.cd_over_m = o(fp.drag_translational * fp.inv_m);
    air.kick = false;
    air.torque = vec3<f32>(0.0f, 0.0f, 0.0f);
    let inv_j = vec3<f32>(fp.inv_jx, fp.inv_jy, fp.inv_jz);
    var state = replay_samples[w.first].meas;
    for (var i = 0u; i < 3u; i++) {
        state[9u + i] = state[9u + i] - h.bias[i];
    }
    var rotor = rotor_target(&fp, sample_cmd(w.first - w.warm - h.delay, h.delay_frac));
    for (var j = 0u; j < w.warm; j++) {
        rotor = rotor_lag(&fp, rotor, rotor_target(&fp, sample_cmd(w.first - w.warm + j - h.delay, h.delay_frac)));
    }
    let vertical = w.kind == REPLAY_VERTICAL;
    var sum = 0.0f;
    for (var j = 0u; j < w.len - 1u; j++) {
        let cmd = sample_cmd(w.first + j - h.delay, h.delay_frac);
        rotor = rotor_lag(&fp, rotor, rotor_target(&fp, cmd));
        let forces = applied(&fp, rotor);
        state = rk4(&fp, state, forces, fp.inv_m, inv_j, air);
        let m = replay_samples[w.first + j + 1u].meas;
        if (vertical) {
            for (var i = 0u; i < 3u; i++) {
                state[3u + i] = m[3u + i];
                state[9u + i] = m[9u + i] - h.bias[i];
                let e = o(o(state[6u + i] - m[6u + i]) * h.inv_scale[2]);
                sum = o(sum + o(e * e));
            }
        } else {
            for (var i = 0u; i < 3u; i++) {
                let er = o(o(o(state[9u + i] + h.bias[i]) - m[9u + i]) * h.inv_scale[0]);
                let ea = o(o(state[3u + i] - m[3u + i]) * h.inv_scale[1]);
                sum = o(o(sum + o(er * er)) + o(ea * ea));
            }
        }
    }
    let cost = o(sum / f32(w.len - 1u));
    replay_costs[pair - dispatch.first_slot] = select(cost, PENALTY, non_finite(cost) || cost >= PENALTY);
}
