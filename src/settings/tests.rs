use super::*;

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scheme {
    Pairs,
    Free,
}
const SCHEME_NAMES: [&str; 2] = ["pairs", "free"];
crate::settings::choice_type!(Scheme, SCHEME_NAMES, [Pairs, Free]);

crate::settings! {
    /// Inner table.
    #[derive(Debug, Clone, PartialEq)]
    pub struct Inner {
        /// Delay, ticks.
        pub delay_ticks: i64 = 0 => field().unit("ticks").min(0.0).max(100.0),
    }
}

crate::settings! {
    /// Test settings.
    #[derive(Debug, Clone, PartialEq)]
    pub struct Demo {
        /// Temperature lambda. Lower is greedier.
        pub temperature: f64 = 0.1 => field().symbol("lambda").aliases(&["lambda"]).positive().sweep(),
        /// Rollouts N.
        pub rollouts: usize = 200 => field().symbol("N").min(1.0).sweep(),
        /// Weights (left, right).
        pub weight: [f64; 2] = [0.06, 0.06] => field().non_negative(),
        /// Anti-windup bound.
        pub lead: Option<f64> = None => field().positive().example("0.05"),
        /// Scheme.
        pub scheme: Scheme = Scheme::Pairs => field().sweep(),
        /// Deadline, s.
        pub deadline_s: f64 = 0.00085 => field().positive().or_infinite(),
        /// A flag.
        pub on: bool = false => field(),
    }
    tables {
        /// The inner table.
        pub inner: Inner,
    }
    hidden {
        /// Not a table key.
        pub seed: u64 = 0,
    }
}

fn table(text: &str) -> toml::Table {
    toml::from_str(text).unwrap()
}

#[test]
fn the_descriptors_carry_what_the_block_writes_once() {
    let names: Vec<&str> = Demo::FIELDS.iter().map(|f| f.name).collect();
    assert_eq!(
        names,
        [
            "temperature",
            "rollouts",
            "weight",
            "lead",
            "scheme",
            "deadline_s",
            "on",
            "inner"
        ]
    );
    let t = &Demo::FIELDS[0];
    assert_eq!((t.symbol, t.shape, t.sweep), ("lambda", Shape::Real, true));
    assert_eq!(t.summary(), "Temperature lambda.");
    assert_eq!((t.default)(), Value::Real(0.1));
    assert_eq!(Demo::FIELDS[1].symbol, "N");
    assert_eq!(Demo::FIELDS[2].symbol, "weight", "no symbol: the name");
    assert!(Demo::FIELDS[3].optional);
    assert_eq!((Demo::FIELDS[3].default)(), Value::Absent);
    assert_eq!(Demo::FIELDS[4].shape, Shape::Choice(&SCHEME_NAMES));
    assert_eq!(Demo::FIELDS[7].shape, Shape::Composite);
    assert_eq!(Demo::default().seed, 0);
}

#[test]
fn a_table_is_read_once_by_name_or_alias_with_typed_errors() {
    let d: Demo = from_table(&table(
        "lambda = 1\nrollouts = 50\nweight = 0.1\nscheme = 'free'\ninner = { delay_ticks = 2 }",
    ))
    .unwrap();
    assert_eq!(d.temperature, 1.0);
    assert_eq!(d.rollouts, 50);
    assert_eq!(d.weight, [0.1, 0.1], "one number stands for both");
    assert_eq!(d.scheme, Scheme::Free);
    assert_eq!(d.inner.delay_ticks, 2);

    let err = from_table::<Demo>(&table("lambda = 1\ntemperature = 2")).unwrap_err();
    assert!(matches!(err, SettingError::Twice { .. }), "{err}");
    let err = from_table::<Demo>(&table("temprature = 1")).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("temprature") && msg.contains("temperature (lambda)"),
        "{msg}"
    );
    assert!(!msg.contains("seed"), "hidden fields are no keys: {msg}");
    let err = from_table::<Demo>(&table("rollouts = 0")).unwrap_err();
    assert_eq!(
        err,
        SettingError::Invalid {
            path: "rollouts".into(),
            value: "0".into(),
            expected: "a whole number >= 1".into(),
        }
    );
    let err = from_table::<Demo>(&table("rollouts = 1.5")).unwrap_err();
    assert!(matches!(err, SettingError::WrongType { .. }), "{err}");
    let err = from_table::<Demo>(&table("scheme = 'mirror'")).unwrap_err();
    assert!(err.to_string().contains("pairs, free"), "{err}");
    let err = from_table::<Demo>(&table("inner = { delay_ticks = -1 }")).unwrap_err();
    assert!(err.to_string().contains("`inner.delay_ticks`"), "{err}");
    let err = from_table::<Demo>(&table("seed = 3")).unwrap_err();
    assert!(matches!(err, SettingError::Unknown { .. }), "{err}");
}

#[test]
fn ranges_refuse_what_they_must() {
    let f = &Demo::FIELDS[0];
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(f.check(&Value::Real(bad)).is_err(), "{bad}");
    }
    assert!(f.check(&Value::Real(1e-9)).is_ok());
    let deadline = &Demo::FIELDS[5];
    assert!(deadline.check(&Value::Real(f64::INFINITY)).is_ok());
    assert!(deadline.check(&Value::Real(f64::NEG_INFINITY)).is_err());
    assert!(deadline.check(&Value::Real(f64::NAN)).is_err());
    assert!(Demo::FIELDS[2].check(&Value::Pair([0.1, -0.1])).is_err());
    assert!(Demo::FIELDS[3].check(&Value::Absent).is_ok());
    assert!(Demo::FIELDS[3].check(&Value::Real(0.0)).is_err());
    assert!(
        Demo::FIELDS[1].check(&Value::Real(3.0)).is_err(),
        "a real is no count"
    );
    assert_eq!(f.expected(), "finite and > 0");
    assert_eq!(Demo::FIELDS[2].expected(), "finite and >= 0");
    assert_eq!(Inner::FIELDS[0].expected(), "a whole number from 0 to 100");
}

#[test]
fn values_set_check_and_travel_as_cells_and_toml() {
    let mut d = Demo::default();
    d.set("lambda", Value::Real(2.0)).unwrap();
    assert_eq!(d.temperature, 2.0);
    assert!(d.set("temperature", Value::Real(-2.0)).is_err());
    assert_eq!(d.temperature, 2.0, "a refused value leaves the field");
    set_path(&mut d, "inner.delay_ticks", Value::Whole(7)).unwrap();
    assert_eq!(d.inner.delay_ticks, 7);
    let err = set_path(&mut d, "inner.delay_ticks", Value::Whole(700)).unwrap_err();
    assert!(
        err.to_string().contains("`inner.delay_ticks` = 700"),
        "{err}"
    );
    d.weight = [-1.0, 0.0];
    assert!(check_fields(&d).is_err());
    d.weight = [0.0, 0.0];
    d.inner.delay_ticks = -3;
    let err = check_fields(&d).unwrap_err();
    assert!(err.to_string().contains("inner.delay_ticks"), "{err}");

    let t = to_table(&Demo::default());
    assert_eq!(t["rollouts"], toml::Value::Integer(200));
    assert_eq!(t["scheme"], toml::Value::String("pairs".into()));
    assert!(!t.contains_key("lead"), "absent: left out");
    let back: Demo = from_table(&t).unwrap();
    assert_eq!(back, Demo::default());

    assert_eq!(Value::Real(0.06).cell(), "0.06");
    assert_eq!(Value::Real(1e6).cell(), "1000000");
    assert_eq!(Value::Real(1e-5).cell(), "1e-5");
    assert_eq!(Value::Pair([0.5, 0.5]).cell(), "0.5");
    assert_eq!(Value::Pair([0.5, 1.0]).cell(), "0.5;1");
    assert_eq!(Value::Count(200).cell(), "200");
    assert_eq!(Value::Choice("pairs").cell(), "pairs");
    assert_eq!(Value::Absent.cell(), "");

    let f = &Demo::FIELDS[4];
    assert_eq!(f.parse_text("free").unwrap(), Value::Choice("free"));
    assert!(f.parse_text("0").is_err());
    assert_eq!(Demo::FIELDS[1].parse_text("50").unwrap(), Value::Count(50));
    assert_eq!(
        Demo::FIELDS[2].parse_text("[1, 2]").unwrap(),
        Value::Pair([1.0, 2.0])
    );
    assert!(Demo::FIELDS[0].parse_text("fast").is_err());
}

#[test]
fn a_cell_reads_back_to_the_value_that_wrote_it() {
    // Field order in Demo: temperature (real), rollouts (count), weight (pair), ..., scheme.
    let cases: [(usize, Value); 7] = [
        (0, Value::Real(0.06)),
        (0, Value::Real(1e-5)),
        (0, Value::Real(1e300)),
        (1, Value::Count(200)),
        (2, Value::Pair([0.5, 0.5])),
        (2, Value::Pair([0.5, 1.0])),
        (4, Value::Choice("free")),
    ];
    for (i, v) in cases {
        let f = &Demo::FIELDS[i];
        let back = f.parse_cell(&v.cell()).unwrap();
        assert_eq!(back, v, "{} via '{}'", f.name, v.cell());
        assert_eq!(back.cell(), v.cell());
    }
    assert_eq!(Demo::FIELDS[0].parse_cell("").unwrap(), Value::Absent);
    for (i, bad) in [
        (0, "0.1;0.2"),
        (1, "2.5"),
        (2, "1;2;3"),
        (4, "loose"),
        (0, "x"),
    ] {
        let err = Demo::FIELDS[i].parse_cell(bad).unwrap_err();
        assert!(err.to_string().contains(Demo::FIELDS[i].name), "{err}");
    }
}
