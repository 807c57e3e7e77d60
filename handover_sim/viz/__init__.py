"""Looking at trials: rerun recordings (`recorder`, fed with the trial's frames;
`diagnostics`, `shapes`, `rrd`, `blueprint`; `recording` re-exports the public names)
and the paper's figures (`blr_figure`)."""
