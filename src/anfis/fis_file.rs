//! MATLAB `.fis` text files (Fuzzy Logic Toolbox format, as documented by
//! MathWorks): Sugeno type, `gaussmf` or `gbellmf` inputs, `linear` outputs,
//! `prod` AND, `wtaver` defuzzification, one rule line per rule. Numbers are
//! written in Rust's shortest round-trip form, so export → import gives the
//! same bits. Import errors name the line.

use super::{Fis, Input, Mf};
use anyhow::{anyhow, bail, Context, Result};
use std::collections::HashMap;
use std::fmt::Write;
use std::path::Path;

fn nums(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The FIS as `.fis` text.
pub fn to_fis_text(fis: &Fis) -> String {
    let mut s = String::new();
    let n = fis.n_inputs();
    let rules = fis.n_rules();
    writeln!(s, "[System]\nName='{}'\nType='sugeno'\nVersion=2.0\nNumInputs={n}\nNumOutputs=1\nNumRules={rules}", fis.name).unwrap();
    s += "AndMethod='prod'\nOrMethod='probor'\nImpMethod='prod'\nAggMethod='sum'\nDefuzzMethod='wtaver'\n";
    for (i, inp) in fis.inputs.iter().enumerate() {
        writeln!(
            s,
            "\n[Input{}]\nName='{}'\nRange=[{}]\nNumMFs={}",
            i + 1,
            inp.name,
            nums(&inp.range),
            inp.mfs.len()
        )
        .unwrap();
        for (j, mf) in inp.mfs.iter().enumerate() {
            let kind = match mf {
                Mf::Gauss { .. } => "gaussmf",
                Mf::Bell { .. } => "gbellmf",
            };
            writeln!(
                s,
                "MF{}='in{}mf{}':'{kind}',[{}]",
                j + 1,
                i + 1,
                j + 1,
                nums(&mf.params())
            )
            .unwrap();
        }
    }
    writeln!(
        s,
        "\n[Output1]\nName='{}'\nRange=[{}]\nNumMFs={rules}",
        fis.output_name,
        nums(&fis.output_range)
    )
    .unwrap();
    for (r, c) in fis.consequents.iter().enumerate() {
        writeln!(s, "MF{}='out1mf{}':'linear',[{}]", r + 1, r + 1, nums(c)).unwrap();
    }
    s += "\n[Rules]\n";
    for r in 0..rules {
        let idx: Vec<String> = fis
            .rule_mfs(r)
            .iter()
            .map(|j| (j + 1).to_string())
            .collect();
        writeln!(s, "{}, {} (1) : 1", idx.join(" "), r + 1).unwrap();
    }
    s
}

pub fn save(fis: &Fis, path: &Path) -> Result<()> {
    crate::fsutil::write_atomic(path, to_fis_text(fis).as_bytes())
}

/// Reads a MATLAB `.fis` file, or the JSON form (`*.json`, as `train --out
/// model.json` writes it); either is validated like an import.
pub fn load(path: &Path) -> Result<Fis> {
    let text = crate::fsutil::read_text(path, crate::limits::MAX_FIS_BYTES, "FIS file")?;
    if path.extension().is_some_and(|e| e == "json") {
        return parse_json(&text).with_context(|| format!("FIS file {}", path.display()));
    }
    parse(&text).with_context(|| format!("FIS file {}", path.display()))
}

/// A FIS from its JSON form, validated (structure, finite and sane parameters).
pub fn parse_json(text: &str) -> Result<Fis> {
    let fis: Fis = serde_json::from_str(text)
        .map_err(|e| anyhow!("not a FIS in quadtune's JSON form: {e}"))?;
    fis.validate()?;
    Ok(fis)
}

struct Section {
    name: String,
    line: usize,
    keys: HashMap<String, (usize, String)>,
    mfs: Vec<(usize, String)>,
    rules: Vec<(usize, String)>,
}

fn unquote(v: &str, line: usize) -> Result<String> {
    let v = v.trim();
    if v.len() >= 2 && v.starts_with('\'') && v.ends_with('\'') {
        Ok(v[1..v.len() - 1].to_string())
    } else {
        bail!("line {line}: expected a quoted string, found {v}")
    }
}

fn array(v: &str, line: usize) -> Result<Vec<f64>> {
    let v = v.trim();
    if !(v.starts_with('[') && v.ends_with(']')) {
        bail!("line {line}: expected [numbers], found {v}");
    }
    v[1..v.len() - 1]
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|s| !s.is_empty())
        .map(|t| match t.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(anyhow!("line {line}: {t:?} is not a finite number")),
        })
        .collect()
}

impl Section {
    fn get(&self, key: &str) -> Result<&(usize, String)> {
        self.keys
            .get(key)
            .ok_or_else(|| anyhow!("line {}: section [{}] has no {key}", self.line, self.name))
    }

    fn usize(&self, key: &str) -> Result<usize> {
        let (l, v) = self.get(key)?;
        v.trim()
            .parse()
            .map_err(|_| anyhow!("line {l}: {key} must be a whole number, found {v}"))
    }

    fn string(&self, key: &str) -> Result<String> {
        let (l, v) = self.get(key)?;
        unquote(v, *l)
    }

    fn range(&self) -> Result<[f64; 2]> {
        let (l, v) = self.get("Range")?;
        let a = array(v, *l)?;
        if a.len() != 2 {
            bail!("line {l}: Range needs 2 numbers, found {}", a.len());
        }
        Ok([a[0], a[1]])
    }
}

/// Parses `.fis` text.
pub fn parse(text: &str) -> Result<Fis> {
    let mut sections: Vec<Section> = Vec::new();
    for (ln, raw) in text.lines().enumerate() {
        let line = ln + 1;
        let t = raw.trim();
        if t.is_empty() || t.starts_with('%') || t.starts_with('#') {
            continue;
        }
        if t.starts_with('[') && t.ends_with(']') && !t.contains('=') {
            sections.push(Section {
                name: t[1..t.len() - 1].to_string(),
                line,
                keys: HashMap::new(),
                mfs: vec![],
                rules: vec![],
            });
            continue;
        }
        let sec = sections
            .last_mut()
            .ok_or_else(|| anyhow!("line {line}: text before the first [section]"))?;
        if sec.name == "Rules" {
            sec.rules.push((line, t.to_string()));
            continue;
        }
        let (k, v) = t
            .split_once('=')
            .ok_or_else(|| anyhow!("line {line}: expected Key=Value, found {t:?}"))?;
        let k = k.trim();
        if k.starts_with("MF") && k[2..].chars().all(|c| c.is_ascii_digit()) && k.len() > 2 {
            sec.mfs.push((line, v.trim().to_string()));
        } else {
            sec.keys.insert(k.to_string(), (line, v.trim().to_string()));
        }
    }
    let find = |name: &str| {
        sections
            .iter()
            .find(|s| s.name == name)
            .ok_or_else(|| anyhow!("missing section [{name}]"))
    };
    let sys = find("System")?;
    let (tl, ty) = sys.get("Type")?;
    if unquote(ty, *tl)?.to_lowercase() != "sugeno" {
        bail!("line {tl}: only Sugeno systems are supported, found Type={ty}");
    }
    for (key, want) in [("AndMethod", "prod"), ("DefuzzMethod", "wtaver")] {
        if let Ok((l, v)) = sys.get(key) {
            if unquote(v, *l)? != want {
                bail!("line {l}: {key} must be '{want}' for an ANFIS, found {v}");
            }
        }
    }
    if sys.usize("NumOutputs")? != 1 {
        bail!(
            "line {}: exactly one output is supported",
            sys.get("NumOutputs")?.0
        );
    }
    let n = sys.usize("NumInputs")?;
    if n == 0 {
        bail!(
            "line {}: NumInputs must be at least 1",
            sys.get("NumInputs")?.0
        );
    }
    let mut inputs = Vec::new();
    for i in 1..=n {
        let s = find(&format!("Input{i}"))?;
        let m = s.usize("NumMFs")?;
        if s.mfs.len() != m {
            bail!(
                "line {}: [Input{i}] declares NumMFs={m} but lists {}",
                s.line,
                s.mfs.len()
            );
        }
        let mut mfs = Vec::new();
        for (l, v) in &s.mfs {
            mfs.push(parse_input_mf(v, *l)?);
        }
        inputs.push(Input {
            name: s.string("Name")?,
            range: s.range()?,
            mfs,
        });
    }
    let out = find("Output1")?;
    let mut outs = Vec::new();
    for (l, v) in &out.mfs {
        let (_, kind, params) = split_mf(v, *l)?;
        if kind != "linear" {
            bail!("line {l}: output MFs must be 'linear' (first-order Sugeno), found '{kind}'");
        }
        if params.len() != n + 1 {
            bail!(
                "line {l}: a linear output MF needs {} coefficients, found {}",
                n + 1,
                params.len()
            );
        }
        outs.push(params);
    }
    let mut fis = Fis {
        name: sys.string("Name")?,
        inputs,
        output_name: out.string("Name")?,
        output_range: out.range()?,
        consequents: vec![],
    };
    let rules = fis.n_rules();
    let declared = sys.usize("NumRules")?;
    let rsec = find("Rules")?;
    if declared != rules || rsec.rules.len() != rules {
        bail!(
            "line {}: a grid-partition ANFIS with these inputs has {rules} rules; NumRules={declared} and [Rules] lists {}",
            rsec.line,
            rsec.rules.len()
        );
    }
    let mut cons: Vec<Option<Vec<f64>>> = vec![None; rules];
    for (l, r) in &rsec.rules {
        let (ante, rest) = r
            .split_once(',')
            .ok_or_else(|| anyhow!("line {l}: expected 'i1 i2 …, o (w) : c', found {r:?}"))?;
        let idx: Vec<usize> = ante
            .split_whitespace()
            .map(|t| {
                t.parse::<usize>()
                    .map_err(|_| anyhow!("line {l}: {t:?} is not an MF index"))
            })
            .collect::<Result<_>>()?;
        if idx.len() != n {
            bail!("line {l}: rule names {} inputs, expected {n}", idx.len());
        }
        let mut flat = 0;
        for (i, &j) in idx.iter().enumerate() {
            let m = fis.inputs[i].mfs.len();
            if j == 0 || j > m {
                bail!("line {l}: input {} MF index {j} is outside 1..={m} (grid-partition rules use every input)", i + 1);
            }
            flat = flat * m + (j - 1);
        }
        let o: usize = rest
            .split_whitespace()
            .next()
            .and_then(|t| t.parse().ok())
            .ok_or_else(|| anyhow!("line {l}: missing the output MF index"))?;
        if o == 0 || o > outs.len() {
            bail!(
                "line {l}: output MF index {o} is outside 1..={}",
                outs.len()
            );
        }
        if cons[flat].is_some() {
            bail!("line {l}: this antecedent combination appears twice");
        }
        cons[flat] = Some(outs[o - 1].clone());
    }
    fis.consequents = cons
        .into_iter()
        .map(|c| c.expect("all rules present: counted above"))
        .collect();
    fis.validate()?;
    Ok(fis)
}

fn split_mf(v: &str, line: usize) -> Result<(String, String, Vec<f64>)> {
    // 'name':'type',[params]
    let (name, rest) = v
        .split_once(':')
        .ok_or_else(|| anyhow!("line {line}: expected 'name':'type',[params], found {v}"))?;
    let (kind, params) = rest
        .split_once(',')
        .ok_or_else(|| anyhow!("line {line}: expected 'name':'type',[params], found {v}"))?;
    Ok((
        unquote(name, line)?,
        unquote(kind, line)?,
        array(params, line)?,
    ))
}

fn parse_input_mf(v: &str, line: usize) -> Result<Mf> {
    let (_, kind, p) = split_mf(v, line)?;
    let need = |k: usize| -> Result<()> {
        if p.len() != k {
            bail!(
                "line {line}: {kind} needs {k} parameters, found {}",
                p.len()
            );
        }
        Ok(())
    };
    let mf = match kind.as_str() {
        "gaussmf" => {
            need(2)?;
            Mf::Gauss {
                sigma: p[0],
                c: p[1],
            }
        }
        "gbellmf" => {
            need(3)?;
            Mf::Bell {
                a: p[0],
                b: p[1],
                c: p[2],
            }
        }
        other => bail!(
            "line {line}: unsupported membership function '{other}' (supported: gaussmf, gbellmf)"
        ),
    };
    let widths_ok = match mf {
        Mf::Gauss { sigma, .. } => sigma > 0.0,
        Mf::Bell { a, b, .. } => a > 0.0 && b > 0.0,
    };
    if !widths_ok {
        bail!("line {line}: {kind} widths must be positive");
    }
    Ok(mf)
}
