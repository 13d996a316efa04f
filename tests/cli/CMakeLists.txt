# end-to-end tests of the expcap program; each engineer adds their own file here
