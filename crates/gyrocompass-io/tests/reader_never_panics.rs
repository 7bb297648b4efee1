//! The log reader and the pipeline never panic on arbitrary input: every outcome is samples or
//! a typed error.

use std::io::Cursor;

use gyrocompass_io::log::{LogOptions, LogReader};
use gyrocompass_io::process::process_readers;
use gyrocompass_pipeline::pipeline::{ProcessOptions, SegmentationChoice};
use gyrocompass_pipeline::Cyclogram;
use proptest::prelude::*;

fn labels() -> Vec<String> {
    Cyclogram::paper().labels().to_vec()
}

fn drain(bytes: Vec<u8>, lenient: bool) {
    let options = LogOptions {
        lenient,
        ..LogOptions::default()
    };
    if let Ok(mut r) = LogReader::from_reader(
        Box::new(Cursor::new(bytes)),
        "fuzz.csv",
        &labels(),
        &options,
    ) {
        while let Ok(Some(_)) = r.next_sample() {}
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        drain(bytes.clone(), false);
        drain(bytes, true);
    }

    #[test]
    fn csv_like_text(rows in proptest::collection::vec(
        ("[-0-9.e]{0,6}", "[-0-9.naif]{0,6}", "(U[0-9])?", "[\"#, ]{0,2}"), 0..60)) {
        let mut text = String::from("time_s,rate_dph,position\n");
        for (t, r, p, junk) in rows {
            text.push_str(&format!("{t},{r},{p}{junk}\n"));
        }
        drain(text.clone().into_bytes(), false);
        drain(text.into_bytes(), true);
    }

    #[test]
    fn pipeline_on_arbitrary_labelled_rows(rows in proptest::collection::vec((0.0f64..5.0, -100.0f64..100.0, 0usize..8), 0..300), lenient in any::<bool>()) {
        let names = ["", "U1", "U2", "U3", "U4", "U5", "U6", "U9"];
        let mut text = String::from("time_s,rate_dph,position\n");
        let mut t = 0.0;
        for (dt, r, p) in rows {
            t += dt;
            text.push_str(&format!("{t},{r},{}\n", names[p]));
        }
        let dwell = gyrocompass_pipeline::dwell::DwellOptions { min_dwell_s: 2.0, ..Default::default() };
        let mut options = ProcessOptions::labelled(Cyclogram::paper(), dwell);
        options.log.lenient = lenient;
        options.estimate.latitude_deg = Some(45.0);
        options.segmentation = SegmentationChoice::Auto;
        if let Ok(reader) = LogReader::from_reader(Box::new(Cursor::new(text.into_bytes())), "p.csv", options.cyclogram.labels(), &options.log) {
            if let Ok(report) = process_readers(vec![reader], &options) {
                let json = serde_json::to_string(&report).unwrap();
                prop_assert!(!json.contains("NaN"));
            }
        }
    }
}
