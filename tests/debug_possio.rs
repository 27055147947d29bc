mod support;
use support::load_dataset;
use aerorom::contract::model::run_realize;
use aerorom::contract::options::parse_realize_options;
use aerorom::numerics::{Form, NoMonitor};
#[test]
fn debug() {
    let dataset = load_dataset("possio_train.json");
    for opts in [
        serde_json::json!({"parametric": {"method": "global_basis"}, "tolerance": 1e-6}),
        serde_json::json!({"parametric": {"method": "global_basis"}, "tolerance": 1e-5}),
        serde_json::json!({"parametric": {"method": "global_basis"}, "tolerance": 1e-6, "pole_cutoff": 2.0}),
        serde_json::json!({"parametric": {"method": "global_basis"}, "tolerance": 1e-6, "stabilize": "drop"}),
        serde_json::json!({"parametric": {"method": "tm_interpolation"}, "tolerance": 1e-6}),
    ] {
        let options = parse_realize_options(Some(&opts)).unwrap();
        let model = match run_realize(&dataset, &options, &NoMonitor) { Ok(m) => m.to_model().unwrap(), Err(e) => { println!("{opts}: {e}"); continue } };
        for mach in [0.15, 0.52] {
            let inst = model.instance(Some(mach), Some(Form::Ode)).unwrap();
            let ss = &inst.state_space;
            let dmax = |m: &Option<faer::Mat<f64>>| m.as_ref().map_or(0.0, |m| m.norm_max());
            let h = inst.state_space.clone();
            let ev = aerorom::numerics::models::evaluate::Evaluator::from_state_space(&h);
            let resp: Vec<String> = [0.5, 2.2, 4.0, 8.0].iter().map(|k| { let r = ev.eval(faer::c64::new(0.0, *k)).unwrap(); format!("k{k}: {:.3} {:.3}", r[(2,2)], r[(0,0)]) }).collect();
            println!("{opts} mach {mach} order {} D0 {:.3e} D1 {:.3e} D2 {:.3e} | {}", ss.order(), ss.d.norm_max(), dmax(&ss.d1), dmax(&ss.d2), resp.join(" "));
            if let Ok(d) = model.instance(Some(mach), Some(Form::Descriptor)) {
                let ev = aerorom::numerics::models::evaluate::Evaluator::from_state_space(&d.state_space);
                let resp: Vec<String> = [0.5, 2.2, 4.0, 8.0].iter().map(|k| { let r = ev.eval(faer::c64::new(0.0, *k)).unwrap(); format!("k{k}: {:.3} {:.3}", r[(2,2)], r[(0,0)]) }).collect();
                println!("   descriptor order {} | {}", d.state_space.order(), resp.join(" "));
            }
        }
    }
}
