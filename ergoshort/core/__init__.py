"""The plan model and what everything stands on: plans, rooms and their grid (`plan`), the token
grammar (`tokens`), the one base of user errors (`errors`), checked numbers (`values`), files
written safely (`safefile`), where data lives (`paths`) and work spread over processes (`shards`).
Imports nothing else of the package."""
