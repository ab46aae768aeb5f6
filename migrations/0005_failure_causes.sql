-- Model 1.2 (issue 10): why a design could not stand, beside the failure itself.
ALTER TABLE designs ADD COLUMN failure_cause TEXT;  -- no_stable_facet | vertex_down | pouch_side_down
