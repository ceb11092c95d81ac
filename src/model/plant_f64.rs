//! An independent f64 quadrotor model, the ground truth the f32 kernel is
//! measured against. It is formulated from the vector equations, not from
//! eq. (15): position and earth-frame velocity with R(η) (eq. 1, 6–8), Euler
//! rates from Ω = T(η)·η̇ solved as a linear system (eq. 3–4), and the body
//! rates from Newton–Euler J·Ω̇ = τ − Ω × JΩ (eq. 11). The actuators invert
//! Ma (eq. 13) numerically. Only the closed form differs; the physics are the
//! paper's, so both models must agree to integration round-off.

use crate::config::PlantConfig;
use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};

/// Rigid-body state in f64.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State64 {
    pub pos: Vector3<f64>,
    pub vel: Vector3<f64>,
    /// ZYX Euler angles (φ, θ, ψ).
    pub eta: Vector3<f64>,
    /// Body rates (p, q, r).
    pub omega: Vector3<f64>,
}

impl State64 {
    pub fn to_array(&self) -> [f64; 12] {
        let mut a = [0.0; 12];
        a[0..3].copy_from_slice(self.pos.as_slice());
        a[3..6].copy_from_slice(self.eta.as_slice());
        a[6..9].copy_from_slice(self.vel.as_slice());
        a[9..12].copy_from_slice(self.omega.as_slice());
        a
    }

    pub fn from_array(a: &[f64; 12]) -> State64 {
        State64 {
            pos: Vector3::new(a[0], a[1], a[2]),
            eta: Vector3::new(a[3], a[4], a[5]),
            vel: Vector3::new(a[6], a[7], a[8]),
            omega: Vector3::new(a[9], a[10], a[11]),
        }
    }

    fn add_scaled(&self, h: f64, d: &State64) -> State64 {
        State64 {
            pos: self.pos + d.pos * h,
            vel: self.vel + d.vel * h,
            eta: self.eta + d.eta * h,
            omega: self.omega + d.omega * h,
        }
    }
}

/// Rotation body → earth, eq. (1): R = Rz(ψ)·Ry(θ)·Rx(φ).
pub fn rotation(eta: &Vector3<f64>) -> Matrix3<f64> {
    let rx = nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), eta[0]);
    let ry = nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), eta[1]);
    let rz = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), eta[2]);
    (rz * ry * rx).into_inner()
}

/// Euler-rate transfer matrix T(η) of eq. (3): Ω = T(η)·η̇.
pub fn transfer(eta: &Vector3<f64>) -> Matrix3<f64> {
    let (sp, cp) = eta[0].sin_cos();
    let (st, ct) = eta[1].sin_cos();
    Matrix3::new(1.0, 0.0, -st, 0.0, cp, sp * ct, 0.0, -sp, cp * ct)
}

/// The f64 plant with its mass and inertia (payload applied by the caller).
#[derive(Debug, Clone)]
pub struct Plant64 {
    pub g: f64,
    pub mass: f64,
    pub inertia: Matrix3<f64>,
    /// Actuation matrix Ma of eq. (13) and its inverse.
    pub ma: Matrix4<f64>,
    pub ma_inv: Matrix4<f64>,
    pub omega_max_sq: f64,
    /// Translational drag c_d, N·s/m.
    pub drag: f64,
    /// Motor time constant τ_m, s (0: rotors at their command).
    pub motor_tau: f64,
}

impl Plant64 {
    pub fn new(p: &PlantConfig) -> Plant64 {
        let (k, l, d) = (p.thrust_coeff, p.arm_length, p.drag_coeff);
        #[rustfmt::skip]
        let ma = Matrix4::new(
            k, k, k, k,
            0.0, -k * l, 0.0, k * l,
            -k * l, 0.0, k * l, 0.0,
            -d, d, -d, d,
        );
        let ma_inv = ma.try_inverse().expect("Ma is invertible for k, l, d > 0");
        Plant64 {
            g: p.g,
            mass: p.mass,
            inertia: Matrix3::from_diagonal(&Vector3::new(p.jx, p.jy, p.jz)),
            ma,
            ma_inv,
            omega_max_sq: p.omega_max * p.omega_max,
            drag: p.drag_coeff_translational,
            motor_tau: p.motor_tau,
        }
    }

    /// The `true_plant` flown by a controller that believes `nominal`: its
    /// allocation inverts the nominal Ma, the rotors are the true ones.
    pub fn controlled(nominal: &PlantConfig, true_plant: &PlantConfig) -> Plant64 {
        Plant64 {
            ma_inv: Plant64::new(nominal).ma_inv,
            ..Plant64::new(true_plant)
        }
    }

    /// The plant after a payload of relative mass `delta`.
    pub fn with_payload(&self, delta: f64, scale_inertia: bool) -> Plant64 {
        let mut p = self.clone();
        p.mass *= 1.0 + delta;
        if scale_inertia {
            p.inertia *= 1.0 + delta;
        }
        p
    }

    /// The controller's allocation U → ωᵢ² (nominal Ma⁻¹), the rotor limits
    /// (clamped ωᵢ²), and what the true rotors produce (true Ma).
    pub fn actuate(&self, u: &Vector4<f64>) -> Vector4<f64> {
        let w = (self.ma_inv * u).map(|v| v.clamp(0.0, self.omega_max_sq));
        self.ma * w
    }

    /// Time derivative of the state under U = (T, τφ, τθ, τψ) in the wind
    /// `wind` (m/s, earth frame): m·v̇ = R·(0, 0, T) − m·g·e₃ + c_d·(w − v).
    pub fn derivative(&self, s: &State64, u: &Vector4<f64>, wind: &Vector3<f64>) -> State64 {
        let thrust_body = Vector3::new(0.0, 0.0, u[0]);
        let force = rotation(&s.eta) * thrust_body + (wind - s.vel) * self.drag;
        let acc = force / self.mass - Vector3::new(0.0, 0.0, self.g);
        let eta_dot = transfer(&s.eta)
            .lu()
            .solve(&s.omega)
            .expect("T(η) is regular inside the envelope");
        let tau = Vector3::new(u[1], u[2], u[3]);
        let j_omega = self.inertia * s.omega;
        let omega_dot = self
            .inertia
            .lu()
            .solve(&(tau - s.omega.cross(&j_omega)))
            .expect("J is regular");
        State64 {
            pos: s.vel,
            vel: acc,
            eta: eta_dot,
            omega: omega_dot,
        }
    }

    /// The controller's allocation alone: the clamped ωᵢ² it commands.
    pub fn commanded_omega_sq(&self, u: &Vector4<f64>) -> Vector4<f64> {
        (self.ma_inv * u).map(|v| v.clamp(0.0, self.omega_max_sq))
    }

    /// Rotor speeds at hover: √(m·g/(4k)) with this plant's m and k.
    pub fn hover_speed(&self) -> f64 {
        (self.mass * self.g / self.ma[(0, 0)] / 4.0).sqrt()
    }

    /// With motor lag: the rigid body under the thrust and torques of the
    /// rotor speeds `w` (U = Ma·(ω₁², …, ω₄²)) and the rotors' first-order
    /// response ẇ = (w_cmd − w)/τ_m, one RK4 step of length h; `kick` is
    /// added to U (the impulse's torque, [`super::cascade_f64::impulse64`]).
    pub fn rk4_lag(
        &self,
        s: &State64,
        w: &Vector4<f64>,
        w_cmd: &Vector4<f64>,
        wind: &Vector3<f64>,
        kick: &Vector4<f64>,
        h: f64,
    ) -> (State64, Vector4<f64>) {
        let f = |s: &State64, w: &Vector4<f64>| {
            let u = self.ma * w.component_mul(w) + kick;
            (self.derivative(s, &u, wind), (w_cmd - w) / self.motor_tau)
        };
        let (k1, r1) = f(s, w);
        let (k2, r2) = f(&s.add_scaled(h / 2.0, &k1), &(w + r1 * (h / 2.0)));
        let (k3, r3) = f(&s.add_scaled(h / 2.0, &k2), &(w + r2 * (h / 2.0)));
        let (k4, r4) = f(&s.add_scaled(h, &k3), &(w + r3 * h));
        let next = State64 {
            pos: s.pos + (k1.pos + k2.pos * 2.0 + k3.pos * 2.0 + k4.pos) * (h / 6.0),
            vel: s.vel + (k1.vel + k2.vel * 2.0 + k3.vel * 2.0 + k4.vel) * (h / 6.0),
            eta: s.eta + (k1.eta + k2.eta * 2.0 + k3.eta * 2.0 + k4.eta) * (h / 6.0),
            omega: s.omega + (k1.omega + k2.omega * 2.0 + k3.omega * 2.0 + k4.omega) * (h / 6.0),
        };
        (next, w + (r1 + r2 * 2.0 + r3 * 2.0 + r4) * (h / 6.0))
    }

    /// One classical RK4 step of length h with U and the wind held.
    pub fn rk4(&self, s: &State64, u: &Vector4<f64>, wind: &Vector3<f64>, h: f64) -> State64 {
        let k1 = self.derivative(s, u, wind);
        let k2 = self.derivative(&s.add_scaled(h / 2.0, &k1), u, wind);
        let k3 = self.derivative(&s.add_scaled(h / 2.0, &k2), u, wind);
        let k4 = self.derivative(&s.add_scaled(h, &k3), u, wind);
        State64 {
            pos: s.pos + (k1.pos + k2.pos * 2.0 + k3.pos * 2.0 + k4.pos) * (h / 6.0),
            vel: s.vel + (k1.vel + k2.vel * 2.0 + k3.vel * 2.0 + k4.vel) * (h / 6.0),
            eta: s.eta + (k1.eta + k2.eta * 2.0 + k3.eta * 2.0 + k4.eta) * (h / 6.0),
            omega: s.omega + (k1.omega + k2.omega * 2.0 + k3.omega * 2.0 + k4.omega) * (h / 6.0),
        }
    }
}
