//! Emission of the generated solver modules as Rust source (`quote`, formatted by
//! `prettyplease`).
//!
//! One module per (horizon, algorithm), named `n{N}_{algorithm}` (`n40_fs`), holding the
//! problem data of [`ProblemData`] as `static`s and a `problem()` that assembles the runtime's
//! [`Problem`] view. Every array is a literal (the largest, the
//! N = 150 factors, about 2·10⁴ values).

use crate::data::ProblemData;
use crate::formulation::Algorithm;
use crate::table::TableData;
use mca_runtime::problem::{ChainId, Problem, Target, ROWS};
use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};
use std::str::FromStr;

/// The float type of the emitted data (the runtime solver is generic over it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FloatType {
    /// `f64`: hosts.
    #[default]
    F64,
    /// `f32`: microcontrollers with a single-precision FPU (values rounded to nearest).
    F32,
}

/// Emission settings, with documented defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct EmitSettings {
    /// Float type of the data. Default `f64`.
    pub float: FloatType,
    /// Also emit `with_horizon()`, which calls a `mca_runtime::problem::WithHorizon` visitor
    /// with the module of a run-time (algorithm, horizon). Default false (a plain data
    /// module).
    pub dispatch: bool,
}

impl Default for EmitSettings {
    fn default() -> Self {
        Self {
            float: FloatType::F64,
            dispatch: false,
        }
    }
}

/// One module to emit.
#[derive(Clone, Debug)]
pub struct ModuleSpec<'a> {
    /// The algorithm.
    pub algorithm: Algorithm,
    /// Its data.
    pub data: &'a ProblemData,
    /// Its explicit table, if one is built.
    pub table: Option<&'a TableData>,
}

/// The emitted source.
#[derive(Clone, Debug, PartialEq)]
pub struct Emitted {
    /// The formatted Rust source, `@generated` header first.
    pub code: String,
}

/// Why emission failed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum EmitError {
    /// A value is NaN or infinite (`quote` cannot write it).
    #[error("non-finite value in {0}")]
    NonFinite(String),
    /// The generated tokens did not parse (a generator bug).
    #[error("generated code does not parse: {0}")]
    Parse(String),
}

/// The module name of a (horizon, algorithm).
pub fn module_name(n: usize, algorithm: Algorithm) -> String {
    format!("n{n}_{}", algorithm.as_str())
}

thread_local! {
    // The float type of the module being emitted (emission is single-threaded and short).
    static FLOAT: std::cell::Cell<FloatType> = const { std::cell::Cell::new(FloatType::F64) };
}

fn float_type() -> TokenStream {
    match FLOAT.with(|f| f.get()) {
        FloatType::F64 => quote!(f64),
        FloatType::F32 => quote!(f32),
    }
}

fn float(x: f64, what: &str) -> Result<TokenStream, EmitError> {
    if !x.is_finite() {
        return Err(EmitError::NonFinite(what.into()));
    }
    // `{:?}` is the shortest representation that reads back to the same value (`0.01`,
    // `1.666666666666667e-7`).
    let text = match FLOAT.with(|f| f.get()) {
        FloatType::F64 => format!("{:?}", x.abs()),
        FloatType::F32 => format!("{:?}", x.abs() as f32),
    };
    let lit = Literal::from_str(&text).map_err(|e| EmitError::Parse(e.to_string()))?;
    Ok(if x.is_sign_negative() && x != 0.0 {
        quote!(-#lit)
    } else {
        quote!(#lit)
    })
}

fn floats(v: &[f64], what: &str) -> Result<Vec<TokenStream>, EmitError> {
    v.iter().map(|&x| float(x, what)).collect()
}

/// The `Problem { .. }` literal of `d`'s fixed part, its slices naming the module's statics.
fn problem_literal(d: &Problem<'_, f64>) -> Result<TokenStream, EmitError> {
    let f = |x: f64, w: &str| float(x, w);
    let rows = d
        .rows
        .iter()
        .map(|r| {
            let chain = match r.chain {
                ChainId::Translation => quote!(ChainId::Translation),
                ChainId::Tilt => quote!(ChainId::Tilt),
            };
            let c = floats(&r.c, "row functional")?;
            let bound = f(r.bound, "row bound")?;
            Ok(quote!(RowSpec { chain: #chain, c: [#(#c),*], bound: #bound }))
        })
        .collect::<Result<Vec<_>, EmitError>>()?;
    let outputs = d
        .outputs
        .iter()
        .map(|o| {
            let c = floats(&o.c, "output functional")?;
            let w = f(o.weight, "output weight")?;
            let t = match o.target {
                Target::F => quote!(Target::F),
                Target::A => quote!(Target::A),
                Target::G => quote!(Target::G),
            };
            Ok(quote!(OutputSpec { c: [#(#c),*], weight: #w, target: #t }))
        })
        .collect::<Result<Vec<_>, EmitError>>()?;
    let ca = d
        .chain_a
        .iter()
        .map(|r| {
            let v = floats(r, "chain A")?;
            Ok(quote!([#(#v),*]))
        })
        .collect::<Result<Vec<_>, EmitError>>()?;
    let cb = floats(&d.chain_b, "chain B")?;
    let iw = floats(&d.input_weight, "input weight")?;
    let w = &d.washout;
    let (k1, k2, k3, delta, s_0, theta_0) = (
        f(w.k1, "k1")?,
        f(w.k2, "k2")?,
        f(w.k3, "k3")?,
        f(w.delta, "delta")?,
        f(w.s_0, "s_0")?,
        f(w.theta_0, "theta_0")?,
    );
    let (dt, stage_scale, w_delta, sigma) = (
        f(d.dt, "dt")?,
        f(d.stage_scale, "stage scale")?,
        f(d.w_delta, "w_delta")?,
        f(d.sigma, "sigma")?,
    );
    Ok(quote! {
    Problem {
                        n: N,
                        dt: #dt,
                        chain_a: [#(#ca),*],
                        chain_b: [#(#cb),*],
                        rows: [#(#rows),*],
                        outputs: [#(#outputs),*],
                        input_weight: [#(#iw),*],
                        washout: WashoutSpec { k1: #k1, k2: #k2, k3: #k3, delta: #delta, s_0: #s_0, theta_0: #theta_0 },
                        stage_scale: #stage_scale,
                        w_delta: #w_delta,
                        sigma: #sigma,
                        rho_levels: &RHO_LEVELS,
                        rho_scale: &RHO_SCALE,
                        factors: &FACTORS,
                    }
        })
}

fn module(spec: &ModuleSpec) -> Result<TokenStream, EmitError> {
    let d = spec.data.problem();
    let name = module_name(d.n, spec.algorithm);
    let ident = format_ident!("{}", name);
    let n = d.n;
    let n_lit = Literal::usize_unsuffixed(n);
    let alg = spec.algorithm.as_str();
    let doc = format!(
        " Horizon N = {n}, algorithm `{alg}`: {} ρ levels, {} factor values.",
        d.rho_levels.len(),
        d.factors.len()
    );
    let problem = problem_literal(&d)?;
    let levels = floats(d.rho_levels, "rho levels")?;
    let n_levels = Literal::usize_unsuffixed(levels.len());
    let scale = d
        .rho_scale
        .iter()
        .map(|r| {
            let v = floats(r, "rho scale")?;
            Ok(quote!([#(#v),*]))
        })
        .collect::<Result<Vec<_>, EmitError>>()?;
    let rows_lit = Literal::usize_unsuffixed(ROWS);
    let ty = float_type();
    let n_factors = Literal::usize_unsuffixed(d.factors.len());

    let factors = floats(d.factors, "factors")?;

    let table_items = table_items(spec.table, n)?;
    let tokens = quote! {
        #[doc = #doc]
        pub mod #ident {
            use mca_runtime::problem::{ChainId, OutputSpec, Problem, RowSpec, Target, WashoutSpec};

            /// Horizon N, steps.
            pub const N: usize = #n_lit;
            /// The algorithm (`fs` or `benchmark`).
            pub const ALGORITHM: &str = #alg;
            /// ADMM penalty levels ρ̄.
            pub static RHO_LEVELS: [#ty; #n_levels] = [#(#levels),*];
            /// Relative ρ per stage and row.
            pub static RHO_SCALE: [[#ty; #rows_lit]; #n_lit] = [#(#scale),*];
            /// Riccati factorization of K per ρ level: per stage the gain K_k (2×6) and H_k⁻¹ (2×2).
            pub static FACTORS: [#ty; #n_factors] = [#(#factors),*];

            #table_items

            /// The runtime's view of this problem (always `Some`: the data are the literals above).
            pub fn problem() -> Option<Problem<'static, #ty>> {
                Some(#problem)
            }
        }
    };
    Ok(tokens)
}

/// The statics of a module's explicit table and its `table()` (which returns `None` when no
/// table is built).
fn table_items(table: Option<&TableData>, n: usize) -> Result<TokenStream, EmitError> {
    let ty = float_type();
    let Some(t) = table else {
        return Ok(quote! {
            /// The explicit table: none is built for this module.
            pub fn table() -> Option<mca_runtime::table::Table<'static, #ty>> {
                None
            }
        });
    };
    let n_lit = Literal::usize_unsuffixed(n);
    let features = Literal::usize_unsuffixed(mca_runtime::table::FEATURES);
    let scale = floats(&t.scale, "table scale")?;
    let (np, nsets, nruns) = (
        Literal::usize_unsuffixed(t.points.len()),
        Literal::usize_unsuffixed(t.set_start.len()),
        Literal::usize_unsuffixed(t.runs.len()),
    );
    let points = t
        .points
        .iter()
        .map(|p| {
            let v: Vec<f64> = p.iter().map(|x| *x as f64).collect();
            let v = floats(&v, "table point")?;
            Ok(quote!([#(#v),*]))
        })
        .collect::<Result<Vec<_>, EmitError>>()?;
    let split = t.split.iter().map(|v| Literal::u8_unsuffixed(*v));
    let set_of = t.set_of.iter().map(|v| Literal::u16_unsuffixed(*v));
    let set_start = t.set_start.iter().map(|v| Literal::u32_unsuffixed(*v));
    let runs = t.runs.iter().map(|v| Literal::u32_unsuffixed(*v));
    let doc = format!(
        " The explicit table: {} training points, {} distinct working sets, {} runs (problem hash {:016x}).",
        t.points.len(),
        t.set_start.len().saturating_sub(1),
        t.runs.len(),
        t.problem_hash
    );
    Ok(quote! {
        /// Training points' features, in k-d tree order.
        pub static TABLE_POINTS: [[#ty; #features]; #np] = [#(#points),*];
        /// Split dimension of each tree node.
        pub static TABLE_SPLIT: [u8; #np] = [#(#split),*];
        /// Working set of each point.
        pub static TABLE_SET_OF: [u16; #np] = [#(#set_of),*];
        /// Where each working set's runs start.
        pub static TABLE_SET_START: [u32; #nsets] = [#(#set_start),*];
        /// The runs (packed, see `mca_runtime::table`).
        pub static TABLE_RUNS: [u32; #nruns] = [#(#runs),*];

        #[doc = #doc]
        pub fn table() -> Option<mca_runtime::table::Table<'static, #ty>> {
            Some(mca_runtime::table::Table {
                n: #n_lit,
                scale: [#(#scale),*],
                points: &TABLE_POINTS,
                split: &TABLE_SPLIT,
                set_of: &TABLE_SET_OF,
                set_start: &TABLE_SET_START,
                runs: &TABLE_RUNS,
            })
        }
    })
}

/// Source of `tuned_settings()`: the runtime [`mca_runtime::Settings`] that `settings` holds
/// (normally [`crate::tuning::GeneratedSolver::settings`] of the tuning file), in `float_type_of`,
/// with the runtime's defaults for the tolerances (which follow the float type). Formatted,
/// for a crate that embeds the solvers without the generator at run time.
pub fn settings_source(
    settings: &mca_runtime::Settings<f64>,
    float_type_of: FloatType,
) -> Result<String, EmitError> {
    FLOAT.with(|f| f.set(float_type_of));
    let ty = float_type();
    let mode = match settings.mode {
        mca_runtime::Mode::Hybrid => quote!(Hybrid),
        mca_runtime::Mode::Admm => quote!(Admm),
    };
    let table = match settings.table {
        mca_runtime::TableUse::Never => quote!(Never),
        mca_runtime::TableUse::ColdSteps => quote!(ColdSteps),
        mca_runtime::TableUse::Always => quote!(Always),
    };
    let a = &settings.admm;
    let rounds = Literal::u32_unsuffixed(settings.rounds);
    let work_budget = Literal::u32_unsuffixed(settings.work_budget);
    let max_iter = Literal::u32_unsuffixed(a.max_iter);
    let check_every = Literal::u32_unsuffixed(a.check_every);
    let (soft, refine, adapt) = (settings.soft_tilt_rate, settings.refine_admm, a.adapt_rho);
    let eps_prim = float(a.eps_prim, "eps_prim")?;
    let eps_dual_abs = float(a.eps_dual_abs, "eps_dual_abs")?;
    let eps_dual_rel = float(a.eps_dual_rel, "eps_dual_rel")?;
    let alpha = float(a.alpha, "alpha")?;
    let file = quote! {
        /// The online settings the tuning file asks for (its `[generated_solver]` table, the
        /// work budget from its step deadline); the KKT and elimination tolerances are the
        /// runtime's defaults for the float type.
        pub fn tuned_settings() -> mca_runtime::Settings<#ty> {
            mca_runtime::Settings {
                mode: mca_runtime::Mode::#mode,
                rounds: #rounds,
                table: mca_runtime::TableUse::#table,
                work_budget: #work_budget,
                soft_tilt_rate: #soft,
                admm: mca_runtime::solver::admm::AdmmSettings {
                    eps_prim: #eps_prim,
                    eps_dual_abs: #eps_dual_abs,
                    eps_dual_rel: #eps_dual_rel,
                    max_iter: #max_iter,
                    check_every: #check_every,
                    alpha: #alpha,
                    adapt_rho: #adapt,
                },
                refine_admm: #refine,
                ..mca_runtime::Settings::default()
            }
        }
    };
    let parsed: syn::File = syn::parse2(file).map_err(|e| EmitError::Parse(e.to_string()))?;
    Ok(prettyplease::unparse(&parsed))
}

/// Emits every module, the dispatch by (algorithm, horizon), and a header naming the tuning.
pub fn emit(
    specs: &[ModuleSpec],
    header: &str,
    settings: &EmitSettings,
) -> Result<Emitted, EmitError> {
    FLOAT.with(|f| f.set(settings.float));
    let ty = float_type();
    let items = specs.iter().map(module).collect::<Result<Vec<_>, _>>()?;
    let arms = specs.iter().map(|s| {
        let ident = format_ident!("{}", module_name(s.data.problem().n, s.algorithm));
        let alg = s.algorithm.as_str();
        let n = Literal::usize_unsuffixed(s.data.problem().n);
        quote!((#alg, #n) => #ident::problem(),)
    });
    let list = specs.iter().map(|s| {
        let alg = s.algorithm.as_str();
        let n = Literal::usize_unsuffixed(s.data.problem().n);
        quote!((#alg, #n))
    });
    let dispatch = if settings.dispatch {
        let arms = specs.iter().map(|s| {
            let ident = format_ident!("{}", module_name(s.data.problem().n, s.algorithm));
            let alg = s.algorithm.as_str();
            let n = Literal::usize_unsuffixed(s.data.problem().n);
            quote!((#alg, #n) => Some(visitor.visit::<{ #ident::N }>(#ident::problem()?, #ident::table())),)
        });
        quote! {
            /// Calls `visitor` with the module of `algorithm` at horizon `n`, if generated.
            pub fn with_horizon<V: mca_runtime::problem::WithHorizon<#ty>>(
                algorithm: &str,
                n: usize,
                visitor: V,
            ) -> Option<V::Output> {
                match (algorithm, n) {
                    #(#arms)*
                    _ => None,
                }
            }
        }
    } else {
        quote!()
    };
    let file = quote! {
        #(#items)*

        /// Every generated (algorithm, horizon).
        pub const GENERATED: &[(&str, usize)] = &[#(#list),*];

        /// The problem of `algorithm` (`fs`, `benchmark`) at horizon `n`, if generated.
        pub fn problem(algorithm: &str, n: usize) -> Option<mca_runtime::problem::Problem<'static, #ty>> {
            match (algorithm, n) {
                #(#arms)*
                _ => None,
            }
        }
        #dispatch
    };
    let parsed: syn::File = syn::parse2(file).map_err(|e| EmitError::Parse(e.to_string()))?;
    let mut code = String::new();
    for line in header.lines() {
        code.push_str("// ");
        code.push_str(line);
        code.push('\n');
    }
    code.push('\n');
    code.push_str(&prettyplease::unparse(&parsed));
    Ok(Emitted { code })
}
