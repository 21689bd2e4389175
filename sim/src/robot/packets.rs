//! What a robot reports: the SIP, SIMSTAT, ENCODER, IO and laser packets, built from its
//! state (the parent module moves it).

use arrayvec::ArrayVec;
use p3d_protocol::packet::sip::{flag_bits, stall_bits};
use p3d_protocol::packet::{EncoderPacket, IoPacket, SimStat, Sip, SipTail};
use p3d_protocol::units::{fix_angle_deg, THPOS_RAD};

use super::SimRobot;
use crate::fleet::Obstacles;

impl SimRobot {
    /// The SIP for this moment (protocol.md §4.5, MobileSim's layout and tail).
    pub fn sip<O: Obstacles + ?Sized>(&mut self, world: &O) -> Sip {
        let conv = self.hot.conv;
        let (vel, rot_vel) = self.drive.velocities();
        let wheel = (rot_vel / conv.diff_conv).to_radians();
        let i16r = |v: f64| v.round().clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16;
        let mut stall = 0u16;
        if self.stalled {
            stall |= stall_bits::LEFT_STALL | stall_bits::RIGHT_STALL;
        }
        let (front, rear) = self.bumpers();
        for i in 0..5u8 {
            if front & (1 << i) != 0 {
                stall |= stall_bits::front_segment(i);
            }
            if rear & (1 << i) != 0 {
                stall |= stall_bits::rear_segment(i);
            }
        }
        let mut flags = 0u16;
        if self.drive.motors_enabled() {
            flags |= flag_bits::MOTORS;
        }
        if self.sonar_on {
            flags |= flag_bits::SONAR_ALL;
        }
        let sonar = if self.sonar_on {
            let pose = self.true_pose;
            let clear = self.bodies_clear(world);
            self.sonar.take_for_sip(&pose, world, clear, &mut self.rng)
        } else {
            ArrayVec::new()
        };
        // Kept for watchers (the live view), with when and from where they were sent.
        for r in &sonar {
            match self.last_sonar.iter_mut().find(|(n, _, _)| *n == r.number) {
                Some(slot) => *slot = (r.number, r.range_raw, self.time),
                None => self.last_sonar.push((r.number, r.range_raw, self.time)),
            }
        }
        let (x_raw, y_raw, th_raw) = if self.hot.mobilesim_timing {
            // MobileSim: pose in whole mm and whole degrees, divided and truncated.
            let deg = self.odo.th.to_degrees().round();
            (
                conv.mm_to_pos_units(self.odo.x.round()),
                conv.mm_to_pos_units(self.odo.y.round()),
                (deg.to_radians() / 0.001534) as i16,
            )
        } else {
            (
                conv.mm_to_pos_units(self.odo.x),
                conv.mm_to_pos_units(self.odo.y),
                (self.odo.th / THPOS_RAD).round() as i64 as i16,
            )
        };
        let compass = self.hot.compass;
        let compass_raw = compass.reading(self.true_pose.rotation.angle(), &mut self.rng);
        let battery = self.battery_dv.min(255) as u8;
        let mut tail = SipTail::mobilesim(battery, self.dig_out, i16r(rot_vel * 10.0));
        tail.battery_x10 = Some(self.battery_dv);
        tail.fault_flags = Some(self.fault_flags);
        tail.temperature_c = Some(self.temperature_c);
        Sip {
            moving: false,
            x_raw,
            y_raw,
            th_raw,
            left_vel_raw: i16r(vel - wheel),
            right_vel_raw: i16r(vel + wheel),
            battery_dv: battery,
            stall_bumpers: stall,
            control_raw: 0,
            flags,
            compass_raw,
            sonar,
            tail,
        }
    }

    /// SIMSTAT (protocol.md §4.8) with this robot's true pose.
    pub fn simstat(&self, step_ms: u16, real_ms: u16, last_ms: u16) -> SimStat {
        let p = &self.true_pose;
        let e = self.odom_error.last;
        let e7 = |v: f64| (v * 1e7).round() as i32;
        SimStat {
            flags: SimStat::FLAG_ODOM_ERROR,
            sim_interval_ms: step_ms,
            real_interval_ms: real_ms,
            last_interval_ms: last_ms,
            true_x_mm: p.translation.x.round() as i32,
            true_y_mm: p.translation.y.round() as i32,
            true_z_mm: 0,
            true_th_deg: fix_angle_deg(p.rotation.angle().to_degrees()).round() as i32,
            gps_quality: -1,
            odom_err_x_e7: e7(e.x),
            odom_err_y_e7: e7(e.y),
            odom_err_th_e7: e7(e.th),
            ..SimStat::default()
        }
    }

    /// ENCODERpac.
    pub fn encoder_packet(&self) -> EncoderPacket {
        let t = |v: f64| v.round().clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32;
        EncoderPacket {
            left_ticks: t(self.encoders.0),
            right_ticks: t(self.encoders.1),
        }
    }

    /// IOpac: one digital input byte (all high), the digital outputs, and one analog channel
    /// carrying the battery voltage divided down to the 0–5 V input (×0.2).
    pub fn io_packet(&self) -> IoPacket {
        let analog = (f64::from(self.battery_dv) / 10.0 * 0.2 / 0.004_882_8).round() as u16;
        IoPacket {
            digital_in: vec![0xFF],
            digital_out: vec![self.dig_out],
            analog_raw: vec![analog.min(0x0FFF)],
        }
    }

    /// One laser scan's packets.
    pub fn laser_packets<O: Obstacles + ?Sized>(
        &mut self,
        world: &O,
    ) -> Vec<p3d_protocol::ServerPacket> {
        let odo = (self.odo.x, self.odo.y, self.odo.th.to_degrees());
        let pose = self.true_pose;
        let clear = self.bodies_clear(world);
        self.laser
            .scan_packets(&pose, odo, world, clear, &mut self.rng)
    }
}
