//! Size optimisation of the game's wasm with Binaryen's `wasm-opt`, and the
//! repair of the table exports that Debian's wasm-opt 108 gets wrong (the
//! module read with `wasmparser`, the one byte patched in place).

use std::path::Path;
use std::process::Command;

use anyhow::{Context, Result};
use wasmparser::{ExternalKind, Parser, Payload, RefType, TypeRef};

/// Shrink the wasm with Binaryen's `wasm-opt -Oz` where it is installed
/// (Debian's `binaryen`); without it, copy it as it is.
pub fn optimise_wasm(from: &Path, to: &Path) -> Result<()> {
    optimise(from, to, "-Oz")
}

/// The studio's wasm: `wasm-opt -O3` (for speed; it is not the participant's).
pub fn optimise_studio(from: &Path, to: &Path) -> Result<()> {
    optimise(from, to, "-O3")
}

fn optimise(from: &Path, to: &Path, level: &str) -> Result<()> {
    let status = Command::new("wasm-opt")
        .args([level, "--enable-bulk-memory", "--enable-sign-ext", "--enable-mutable-globals"])
        .args(["--enable-nontrapping-float-to-int", "--enable-reference-types", "--enable-multivalue"])
        .arg(from)
        .arg("-o")
        .arg(to)
        .status();
    match status {
        Ok(s) if s.success() => {
            let original = std::fs::read(from)?;
            let mut optimised = std::fs::read(to)?;
            match fix_table_exports(&original, &mut optimised) {
                Ok(fixed) => {
                    if fixed > 0 {
                        println!("wasm-opt: {fixed} table export(s) pointed at the wrong table; fixed");
                    }
                    std::fs::write(to, &optimised)?;
                    println!("wasm-opt {level}: {} -> {} bytes", original.len(), optimised.len());
                }
                Err(e) => {
                    println!("wasm-opt output unusable ({e}): the wasm is not size-optimised");
                    std::fs::copy(from, to)?;
                }
            }
            Ok(())
        }
        Ok(s) => anyhow::bail!("wasm-opt failed ({s})"),
        Err(_) => {
            println!("wasm-opt not found (Debian: apt-get install binaryen): the wasm is not size-optimised");
            std::fs::copy(from, to)?;
            Ok(())
        }
    }
}

/// A table export: name, table index, and the offset of the index's byte.
type TableExport = (String, u32, usize);

/// A module's table element types (imported tables first) and its table
/// exports.
fn wasm_tables(m: &[u8]) -> Result<(Vec<RefType>, Vec<TableExport>)> {
    let (mut types, mut exports) = (Vec::new(), Vec::new());
    for payload in Parser::new(0).parse_all(m) {
        match payload? {
            Payload::ImportSection(reader) => {
                for import in reader.into_imports() {
                    if let TypeRef::Table(t) = import?.ty {
                        types.push(t.element_type);
                    }
                }
            }
            Payload::TableSection(reader) => {
                for table in reader {
                    types.push(table?.ty.element_type);
                }
            }
            Payload::ExportSection(reader) => {
                for item in reader.into_iter_with_offsets() {
                    let (offset, export) = item?;
                    if export.kind != ExternalKind::Table {
                        continue;
                    }
                    // The entry: the name's length (LEB128) and bytes, the kind byte, then the index.
                    let len = export.name.len();
                    let leb_len = (1..=5).find(|&k| len < 1usize << (7 * k)).context("name too long")?;
                    let at = offset + leb_len + len + 1;
                    anyhow::ensure!(
                        m.get(at) == Some(&(export.index as u8)) && export.index < 128,
                        "a table index of more than one byte"
                    );
                    exports.push((export.name.to_string(), export.index, at));
                }
            }
            _ => {}
        }
    }
    Ok((types, exports))
}

/// Debian's wasm-opt 108 writes the export of wasm-bindgen's externref table
/// with the index of the function table. Point every table export of
/// `optimised` back at a table of the type it had in `original`; returns
/// how many were fixed.
pub fn fix_table_exports(original: &[u8], optimised: &mut [u8]) -> Result<usize> {
    let (types0, exports0) = wasm_tables(original)?;
    let (types1, exports1) = wasm_tables(optimised)?;
    let mut fixed = 0;
    for (name, index, at) in exports1 {
        let want = exports0
            .iter()
            .find(|e| e.0 == name)
            .and_then(|e| types0.get(e.1 as usize))
            .copied()
            .with_context(|| format!("table export {name} is not in the original"))?;
        if types1.get(index as usize) == Some(&want) {
            continue;
        }
        let candidates: Vec<usize> = (0..types1.len()).filter(|&t| types1[t] == want).collect();
        anyhow::ensure!(candidates.len() == 1 && candidates[0] < 128, "cannot tell which table {name} is");
        optimised[at] = candidates[0] as u8;
        fixed += 1;
    }
    Ok(fixed)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A module with a function table and an externref table, and an
    /// export of table `exported` named `ext`.
    fn module(exported: u8) -> Vec<u8> {
        let mut m = b"\0asm\x01\0\0\0".to_vec();
        // Table section: two tables, funcref then externref, each with minimum 1.
        m.extend([4, 7, 2, 0x70, 0x00, 1, 0x6f, 0x00, 1]);
        // Export section: `ext`, a table, index `exported`.
        m.extend([7, 7, 1, 3, b'e', b'x', b't', 1, exported]);
        m
    }

    #[test]
    fn table_exports_are_read() {
        let (types, exports) = wasm_tables(&module(1)).unwrap();
        assert_eq!(types, [RefType::FUNCREF, RefType::EXTERNREF]);
        // 8 header bytes, 9 of the table section, then the export section's
        // id, size, count, the name (length and 3 bytes) and the kind: the
        // index is byte 25.
        assert_eq!(exports, [("ext".to_string(), 1, 25)]);
        assert_eq!(module(1)[25], 1);
    }

    #[test]
    fn a_table_export_pointed_at_the_wrong_table_is_fixed() {
        let original = module(1);
        let mut optimised = module(0);
        assert_eq!(fix_table_exports(&original, &mut optimised).unwrap(), 1);
        assert_eq!(optimised, original);
        // Nothing to fix the second time.
        assert_eq!(fix_table_exports(&original, &mut optimised).unwrap(), 0);
    }

    #[test]
    fn a_module_that_is_not_wasm_is_refused() {
        let mut optimised = b"not wasm".to_vec();
        assert!(fix_table_exports(&module(1), &mut optimised).is_err());
    }
}
