"""Reports: the report folder of a traverse (traverse: summary, figures, animation), a plan's plots after the
paper's Fig. 7 and 8 (plots), and the traverse's animated GIF (animate)."""
