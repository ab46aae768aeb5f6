-- Model 1.3 (issue 17): how often the anchor changes on the slow unfold, beside N_change.
ALTER TABLE designs ADD COLUMN n_anchor_change INTEGER;  -- NULL where n_change is
