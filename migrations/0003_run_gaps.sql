-- The parts of a run's search areas its swaths did not see (engine/gaps.h's
-- FeatureCollection, JSON), stored by the run monitor when the run ends; NULL for a
-- run that has not ended, failed, or ended before this column existed.
ALTER TABLE runs ADD COLUMN gaps TEXT;
