//! Rerun conversion of Tandem recordings (being written).

/// Saves a tiny file (build probe).
pub fn probe(path: &str) -> Result<(), Box<dyn std::error::Error>> {
    let rec = rerun::RecordingStreamBuilder::new("tandem").save(path)?;
    rec.log("world/probe", &rerun::Points3D::new([(0.0, 0.0, 0.0)]))?;
    Ok(())
}
