//! The settings' checks and presets, and what a tick too large for memory does.

use super::*;

#[test]
fn validation_names_the_field() {
    let cases: [(&str, MppiSettings); 12] = [
        (
            "rollouts",
            MppiSettings {
                rollouts: 0,
                ..settings()
            },
        ),
        (
            "horizon",
            MppiSettings {
                horizon: 0,
                ..settings()
            },
        ),
        (
            "chunk_rollouts",
            MppiSettings {
                chunk_rollouts: 0,
                ..settings()
            },
        ),
        (
            "dt",
            MppiSettings {
                dt: -0.001,
                ..settings()
            },
        ),
        (
            "dt",
            MppiSettings {
                dt: f64::NAN,
                ..settings()
            },
        ),
        (
            "exploration_variance",
            MppiSettings {
                exploration_variance: 0.0,
                ..settings()
            },
        ),
        (
            "temperature",
            MppiSettings {
                temperature: f64::NAN,
                ..settings()
            },
        ),
        (
            "tracking_weight",
            MppiSettings {
                tracking_weight: -1.0,
                ..settings()
            },
        ),
        (
            "limit_penalty",
            MppiSettings {
                limit_penalty: f64::NAN,
                ..settings()
            },
        ),
        (
            "control_weight",
            MppiSettings {
                control_weight: [0.0, -1.0],
                ..settings()
            },
        ),
        (
            "deadline_s",
            MppiSettings {
                deadline_s: f64::NAN,
                ..settings()
            },
        ),
        (
            "max_position_lead",
            MppiSettings {
                max_position_lead: Some(0.0),
                ..settings()
            },
        ),
    ];
    for (name, s) in cases {
        let err = s.validate().unwrap_err();
        let SettingError::Invalid { path, .. } = &err else {
            panic!("{err}")
        };
        assert_eq!(path, name);
        assert!(err.to_string().contains(name));
        assert!(Mppi::new(s, Arc::new(LinearMapping)).is_err());
    }
    assert!(MppiSettings::default().validate().is_ok());
}

#[test]
fn settings_load_from_toml_with_paper_defaults() {
    let table: toml::Table = "temperature = 1.0\ndeadline_s = inf".parse().unwrap();
    let s: MppiSettings = crate::settings::from_table(&table).unwrap();
    assert_eq!(s.temperature, 1.0);
    assert_eq!(s.deadline_s, f64::INFINITY);
    assert_eq!(
        (s.rollouts, s.horizon, s.exploration_variance),
        (200, 3, 9.0)
    );
    let typo: toml::Table = "rolouts = 10".parse().unwrap();
    assert!(crate::settings::from_table::<MppiSettings>(&typo).is_err());
}

#[test]
fn a_tick_too_large_for_memory_is_refused_before_anything_is_allocated() {
    let s = MppiSettings {
        rollouts: 2_000_001,
        horizon: 2,
        ..MppiSettings::default()
    };
    let SettingError::Invalid { path, .. } = s.validate().unwrap_err() else {
        panic!()
    };
    assert_eq!(path, "rollouts");
    let at_bound = MppiSettings {
        rollouts: MAX_ROLLOUT_STEPS / 20,
        horizon: 20,
        ..MppiSettings::default()
    };
    assert!(at_bound.validate().is_ok());
}

#[test]
fn the_paper_literal_preset_sets_the_four_choices_and_a_table_overrides_it() {
    let table: toml::Table = "preset = \"paper_literal\"\nshift = \"repeat\"\ntemperature = 1.0\n"
        .parse()
        .unwrap();
    let expanded = super::super::with_preset(&table).unwrap();
    let s: MppiSettings = crate::settings::from_table(&expanded).unwrap();
    assert_eq!(s.rollout_origin, RolloutOrigin::Measured);
    assert_eq!(s.sampling, Sampling::Independent);
    assert_eq!(s.control_cost, ControlCost::Information);
    assert_eq!(s.shift, Shift::Repeat, "the table's own key wins");
    assert_eq!(s.temperature, 1.0);
    let bad: toml::Table = "preset = \"williams\"".parse().unwrap();
    let err = (super::super::KIND.parse)(&bad).unwrap_err().to_string();
    assert!(
        err.contains("williams") && err.contains("paper_literal"),
        "{err}"
    );
}
