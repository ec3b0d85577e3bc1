//! RoadSpec: TOML/JSON form, defaults, and validation errors naming field and value.

use rollsweep_road::{
    CoherenceMode, CoherenceSpec, Cutoff, IsoClass, IsoSpec, PeriodicRear, PeriodicSpec, RearDelay,
    Road, RoadError, RoadSpec, TfCoefficients, check,
};

fn parse(s: &str) -> Result<RoadSpec, toml::de::Error> {
    toml::from_str(s)
}

#[test]
fn toml_examples_parse_with_defaults() {
    let iso = parse(
        r#"
        kind = "iso"
        class = "E"
        cutoff = { spatial_cpm = 0.011 }
        coherence = { custom = { a0 = 1.0, b0 = 1.0, b1 = 0.1 } }
        mode = "psd_preserving"
        rear_delay = "pade"
        grid_dx_m = 0.02
        envelope_m = 0.15
        "#,
    )
    .expect("parses");
    assert_eq!(
        iso,
        RoadSpec::Iso(IsoSpec {
            class: IsoClass::E,
            gd_n0_m3: None,
            allow_out_of_range: false,
            cutoff: Cutoff::SpatialCpm(0.011),
            coherence: CoherenceSpec::Custom(TfCoefficients {
                a0: 1.0,
                b0: 1.0,
                b1: 0.1,
                ..TfCoefficients::default()
            }),
            mode: CoherenceMode::PsdPreserving,
            rear_delay: RearDelay::Pade,
            grid_dx_m: 0.02,
            envelope_m: 0.15,
            scale: 1.0,
        })
    );
    // Every optional field defaults: class C, the paper's 0.01 Hz, coh3, paper mode,
    // exact delay, 0.01 m grid, 0.2 m tyre envelope.
    let bare = parse(r#"kind = "iso""#).expect("parses");
    assert_eq!(bare, RoadSpec::Iso(IsoSpec::default()));
    let RoadSpec::Iso(d) = &bare else { panic!() };
    assert_eq!(d.class, IsoClass::C);
    assert_eq!(d.cutoff, Cutoff::TemporalHz(0.01));
    assert_eq!(d.coherence, CoherenceSpec::Coh3);
    assert_eq!(d.mode, CoherenceMode::Paper);
    assert_eq!(d.rear_delay, RearDelay::Exact);
    assert_eq!(d.grid_dx_m, 0.01);
    assert_eq!(d.envelope_m, 0.2);
    assert_eq!(d.envelope_steps(), 20);
    assert_eq!(d.gd_n0(), 256e-6);
    let RoadSpec::Iso(e) =
        parse("kind = \"iso\"\ngrid_dx_m = 0.02\nenvelope_m = 0.155").expect("parses")
    else {
        panic!()
    };
    assert_eq!(
        e.envelope_steps(),
        8,
        "0.155 m rounded to whole 0.02 m steps"
    );
    assert!((e.effective_envelope_m() - 0.16).abs() < 1e-15);

    let per = parse(
        r#"
        kind = "periodic"
        amplitude_m = 0.02
        wavelength_m = 10.0
        phase_deg = 90.0
        rear = "wheelbase_delay"
        "#,
    )
    .expect("parses");
    assert_eq!(
        per,
        RoadSpec::Periodic(PeriodicSpec {
            amplitude_m: 0.02,
            wavelength_m: Some(10.0),
            frequency_hz: None,
            phase_deg: 90.0,
            road_phase_deg: 0.0,
            rear: PeriodicRear::WheelbaseDelay,
        })
    );
    assert_eq!(parse(r#"kind = "none""#).expect("parses"), RoadSpec::None);
    assert_eq!(RoadSpec::default(), RoadSpec::None);
    let explicit =
        parse("kind = \"iso\"\ngd_n0_m3 = 3.0e-4\ncoherence = \"coh1\"").expect("parses");
    let RoadSpec::Iso(e) = explicit else { panic!() };
    assert_eq!(e.gd_n0(), 3.0e-4, "explicit value overrides class");
}

#[test]
fn round_trips_through_toml_and_json() {
    let specs = [
        RoadSpec::None,
        RoadSpec::Periodic(PeriodicSpec {
            amplitude_m: 0.05,
            wavelength_m: None,
            frequency_hz: Some(1.4),
            phase_deg: 180.0,
            road_phase_deg: 12.5,
            rear: PeriodicRear::InPhase,
        }),
        RoadSpec::Iso(IsoSpec {
            gd_n0_m3: Some(1e-3),
            cutoff: Cutoff::SpatialCpm(0.011),
            coherence: CoherenceSpec::Custom(TfCoefficients::gain(0.5)),
            envelope_m: 0.0,
            scale: 2.0,
            ..IsoSpec::default()
        }),
        RoadSpec::Iso(IsoSpec::default()),
    ];
    for s in specs {
        let t = toml::to_string(&s).expect("serialises");
        assert_eq!(parse(&t).expect("parses back"), s, "{t}");
        let j = serde_json::to_string(&s).expect("serialises");
        assert_eq!(
            serde_json::from_str::<RoadSpec>(&j).expect("parses back"),
            s,
            "{j}"
        );
    }
}

#[test]
fn unknown_fields_and_values_are_rejected() {
    for bad in [
        "kind = \"iso\"\nclas = \"C\"",
        "kind = \"iso\"\nclass = \"I\"",
        "kind = \"periodic\"\namplitude_m = 0.1\nwavelength_m = 5.0\nphase = 3.0",
        "kind = \"iso\"\ncutoff = { temporal_hz = 0.01, spatial_cpm = 0.011 }",
        "kind = \"iso\"\ncoherence = \"coh5\"",
        "kind = \"iso\"\ncoherence = { custom = { a3 = 1.0 } }",
        "kind = \"iso\"\nmode = \"psd\"",
        "kind = \"bumpy\"",
        "kind = \"none\"\namplitude_m = 1.0",
    ] {
        assert!(parse(bad).is_err(), "accepted: {bad}");
    }
}

fn invalid(field: &'static str, value: f64) -> impl Fn(&RoadError) -> bool {
    move |e| matches!(e, RoadError::InvalidValue { field: f, value: v, .. } if *f == field && (v == &value || (v.is_nan() && value.is_nan())))
}

#[test]
fn validation_errors_name_the_field_and_value() {
    let per = |amplitude_m, wavelength_m, frequency_hz| {
        RoadSpec::Periodic(PeriodicSpec {
            amplitude_m,
            wavelength_m,
            frequency_hz,
            phase_deg: 0.0,
            road_phase_deg: 0.0,
            rear: PeriodicRear::InPhase,
        })
    };
    let e = per(-0.01, Some(5.0), None)
        .validate()
        .expect_err("negative amplitude");
    assert!(invalid("road.amplitude_m", -0.01)(&e), "{e}");
    assert!(e.to_string().contains("road.amplitude_m = -0.01"), "{e}");
    let e = per(0.01, Some(-5.0), None)
        .validate()
        .expect_err("negative wavelength");
    assert!(invalid("road.wavelength_m", -5.0)(&e), "{e}");
    let e = per(0.01, None, Some(0.0))
        .validate()
        .expect_err("zero frequency");
    assert!(invalid("road.frequency_hz", 0.0)(&e), "{e}");
    assert_eq!(
        per(0.01, Some(5.0), Some(1.0)).validate(),
        Err(RoadError::PeriodicFrequency {
            wavelength_m: Some(5.0),
            frequency_hz: Some(1.0)
        })
    );
    assert!(matches!(
        per(0.01, None, None).validate(),
        Err(RoadError::PeriodicFrequency { .. })
    ));
    let mut p = PeriodicSpec {
        amplitude_m: 0.01,
        wavelength_m: Some(5.0),
        frequency_hz: None,
        phase_deg: f64::NAN,
        road_phase_deg: 0.0,
        rear: PeriodicRear::InPhase,
    };
    assert!(invalid("road.phase_deg", f64::NAN)(
        &p.validate().expect_err("nan")
    ));
    p.phase_deg = 0.0;
    p.validate().expect("valid");

    let iso = |f: &dyn Fn(&mut IsoSpec)| {
        let mut s = IsoSpec::default();
        f(&mut s);
        RoadSpec::Iso(s)
    };
    // Roughness above class H, and its override.
    let e = iso(&|s| s.gd_n0_m3 = Some(0.6))
        .validate()
        .expect_err("above H");
    assert_eq!(
        e,
        RoadError::RoughnessOutOfRange {
            value: 0.6,
            max: 524_288e-6
        }
    );
    assert!(
        e.to_string().contains("road.gd_n0_m3") && e.to_string().contains("allow_out_of_range")
    );
    iso(&|s| {
        s.gd_n0_m3 = Some(0.6);
        s.allow_out_of_range = true;
    })
    .validate()
    .expect("allowed");
    // Upper bound of H itself is in range; non-positive never is.
    iso(&|s| s.gd_n0_m3 = Some(524_288e-6))
        .validate()
        .expect("H upper bound");
    for bad in [0.0, -1e-6, f64::NAN] {
        let e = iso(&|s| {
            s.gd_n0_m3 = Some(bad);
            s.allow_out_of_range = true;
        })
        .validate()
        .expect_err("non-positive");
        assert!(invalid("road.gd_n0_m3", bad)(&e), "{e}");
    }
    let e = iso(&|s| s.cutoff = Cutoff::TemporalHz(-0.01))
        .validate()
        .expect_err("cut-off");
    assert!(invalid("road.cutoff.temporal_hz", -0.01)(&e), "{e}");
    let e = iso(&|s| s.cutoff = Cutoff::SpatialCpm(0.0))
        .validate()
        .expect_err("cut-off");
    assert!(invalid("road.cutoff.spatial_cpm", 0.0)(&e), "{e}");
    let e = iso(&|s| s.grid_dx_m = 0.0).validate().expect_err("dx");
    assert!(invalid("road.grid_dx_m", 0.0)(&e), "{e}");
    let e = iso(&|s| s.grid_dx_m = 2.0).validate().expect_err("dx");
    assert!(invalid("road.grid_dx_m", 2.0)(&e), "{e}");
    for bad in [-0.1, 6.0, f64::NAN] {
        let e = iso(&|s| s.envelope_m = bad)
            .validate()
            .expect_err("envelope");
        assert!(invalid("road.envelope_m", bad)(&e), "{e}");
    }
    iso(&|s| s.envelope_m = 0.0).validate().expect("raw road");
    // Unstable custom TF and |G31| > 1.
    let e = iso(&|s| {
        s.coherence = CoherenceSpec::Custom(TfCoefficients {
            a0: 0.5,
            b0: 1.0,
            b1: -0.2,
            ..TfCoefficients::default()
        })
    })
    .validate()
    .expect_err("unstable");
    assert_eq!(
        e,
        RoadError::UnstableDenominator {
            field: "road.coherence.custom",
            b0: 1.0,
            b1: -0.2,
            b2: 0.0
        }
    );
    let e = iso(&|s| s.coherence = CoherenceSpec::Custom(TfCoefficients::gain(1.5)))
        .validate()
        .expect_err("gain");
    assert!(
        matches!(e, RoadError::CoherenceAboveOne { field: "road.coherence.custom", max_gain, at_hz } if (max_gain - 1.5).abs() < 1e-12 && at_hz == 0.0),
        "{e}"
    );
    let e = iso(&|s| {
        s.coherence = CoherenceSpec::Custom(TfCoefficients {
            a0: 0.0,
            ..TfCoefficients::default()
        })
    })
    .validate()
    .expect_err("b0 = 0");
    assert!(matches!(e, RoadError::UnstableDenominator { .. }), "{e}");

    // Generation arguments.
    let ok = RoadSpec::Iso(IsoSpec::default());
    let e = Road::generate(&ok, 0.0, 2.6, 10.0, 0).expect_err("speed");
    assert!(invalid("speed_mps", 0.0)(&e), "{e}");
    let e = Road::generate(&ok, 15.0, -1.0, 10.0, 0).expect_err("wheelbase");
    assert!(invalid("wheelbase_m", -1.0)(&e), "{e}");
    let e = Road::generate(&ok, 15.0, 2.6, f64::INFINITY, 0).expect_err("duration");
    assert!(invalid("duration_s", f64::INFINITY)(&e), "{e}");
    let e = Road::generate(&ok, 15.0, 2.6, 1e9, 0).expect_err("too many samples");
    assert!(
        matches!(
            e,
            RoadError::GridTooLarge {
                field: "road.grid_dx_m",
                ..
            }
        ),
        "{e}"
    );
    let road = Road::generate(&ok, 15.0, 2.6, 1.0, 0).expect("valid");
    assert!(invalid("dt_s", -0.1)(
        &road.sample(-0.1, 1.0).expect_err("dt")
    ));
    // The check needs a random road.
    assert_eq!(
        check(&RoadSpec::None, 15.0, 2.6, 10.0, &Default::default()).expect_err("none"),
        RoadError::NotStochastic { kind: "none" }
    );
}
