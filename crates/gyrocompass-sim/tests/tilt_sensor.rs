//! The tilt sensor is additive: with it every other column of every row and the truth's other
//! fields are the same; its readings are the table model's (docs/simulator.md, "Tilt sensor").

use gyrocompass_pipeline::source::TiltReading;
use gyrocompass_pipeline::Cyclogram;
use gyrocompass_sim::tilt_sensor::{self, TiltSensorKind};
use gyrocompass_sim::{preset, simulate, Row, SimError, Sink};

/// One row: time, rate, label, table azimuth and elevation, temperature, tilt reading.
type Kept = (f64, f64, Option<String>, f64, f64, f64, Option<TiltReading>);

#[derive(Default)]
struct Rows {
    rows: Vec<Kept>,
}

impl Sink for Rows {
    fn begin_power_on(&mut self, _: u32) -> Result<(), SimError> {
        Ok(())
    }
    fn row(&mut self, r: &Row<'_>) -> Result<(), SimError> {
        self.rows.push((
            r.time_s,
            r.rate_dph,
            r.label.map(str::to_string),
            r.table_azimuth_deg,
            r.table_elevation_deg,
            r.temperature_c,
            r.tilt,
        ));
        Ok(())
    }
    fn end_power_on(&mut self) -> Result<(), SimError> {
        Ok(())
    }
}

#[test]
fn the_tilt_sensor_changes_no_other_column() {
    let mut model = preset::cvg43_paper();
    model.campaign.cycles_per_power_on = 2;
    let c = Cyclogram::paper();
    let mut plain = Rows::default();
    let t_plain = simulate(&model, &c, 5, &mut plain).unwrap();
    for kind in [TiltSensorKind::Accelerometer, TiltSensorKind::Inclinometer] {
        let mut m = model.clone();
        m.tilt_sensor = Some(tilt_sensor::for_preset("cvg43-paper", kind));
        let mut with = Rows::default();
        let t_with = simulate(&m, &c, 5, &mut with).unwrap();
        assert_eq!(plain.rows.len(), with.rows.len());
        for (a, b) in plain.rows.iter().zip(&with.rows) {
            assert_eq!((a.0, a.1, a.3, a.4, a.5), (b.0, b.1, b.3, b.4, b.5));
            assert_eq!(&a.2, &b.2);
            assert!(a.6.is_none() && b.6.is_some());
        }
        for (a, b) in t_plain.dwells.iter().zip(&t_with.dwells) {
            assert_eq!(a.expected_value_dph, b.expected_value_dph);
            assert!(a.level_axis.is_none());
            let axis = b.level_axis.unwrap();
            // The true axis is a unit vector; for a horizontal dwell its elevation is the
            // tilt's (up to 0.37°, and 0.8° less in the second power-on by the creep) plus the
            // 0.2° misalignment.
            let n = axis.iter().map(|v| v * v).sum::<f64>();
            assert!((n - 1.0).abs() < 1e-12);
            if b.elevation_deg == 0.0 {
                assert!(axis[2].abs() < 1.5f64.to_radians().sin());
            }
        }
    }
}

#[test]
fn noise_free_readings_are_the_table_model() {
    // Level creep off, the preset's tilt (0.211°, 0.301°), no noise, no bias: the inclinometer
    // reads the base's tilt; the along accelerometer at U1 reads g·sin of the axis elevation.
    let mut model = preset::cvg43_paper();
    model.table.tilt_creep_x_deg_per_day = 0.0;
    model.table.tilt_creep_y_deg_per_day = 0.0;
    model.table.index_random_sigma_deg = 0.0;
    model.table.index_systematic_sigma_deg = 0.0;
    model.table.rehome_sigma_deg = 0.0;
    model.sensor.misalignment_elevation_deg = 0.0;
    model.campaign.cycles_per_power_on = 1;
    model.campaign.power_ons = 1;
    let quiet = |kind| tilt_sensor::TiltSensorModel {
        accel_noise_ug_per_rt_hz: 0.0,
        accel_bias_ug: 0.0,
        inclinometer_noise_arcsec_per_rt_hz: 0.0,
        inclinometer_bias_arcsec: 0.0,
        ..tilt_sensor::tactical_mems(kind)
    };
    let c = Cyclogram::paper();
    let mut m = model.clone();
    m.tilt_sensor = Some(quiet(TiltSensorKind::Inclinometer));
    let mut rows = Rows::default();
    simulate(&m, &c, 1, &mut rows).unwrap();
    let Some(TiltReading::Base { x_deg, y_deg }) = rows.rows[100].6 else {
        panic!("no inclinometer reading");
    };
    // x exactly (the table's x axis is lowered by tilt_x); y, orthogonalised against x, is
    // lowered by tilt_y (1 − tilt_x²) to first order: 4·10⁻⁶° less.
    assert!((x_deg - 0.211).abs() < 1e-12, "{x_deg}");
    let a = 0.211f64.to_radians();
    assert!((y_deg - 0.301 * (1.0 - a * a)).abs() < 1e-8, "{y_deg}");
    m.tilt_sensor = Some(quiet(TiltSensorKind::Accelerometer));
    let mut rows = Rows::default();
    simulate(&m, &c, 1, &mut rows).unwrap();
    let u1 = rows
        .rows
        .iter()
        .find(|r| r.2.as_deref() == Some("U1"))
        .unwrap();
    let Some(TiltReading::Accel { along_mps2, .. }) = u1.6 else {
        panic!("no accelerometer reading");
    };
    let expected = -gyrocompass_core::tilt::STANDARD_GRAVITY_MPS2 * 0.211f64.to_radians().sin();
    assert!(
        (along_mps2 - expected).abs() < 1e-12,
        "{along_mps2} vs {expected}"
    );
}
